// A Foxglove WebSocket client that subscribes to every channel and then stops reading (the TCP
// receive window fills, the server's send backlog grows): the server must drop frames for it,
// never block the session. Prints "subscribed N" once subscribed, then holds the connection
// open, unread, until killed or HOLD_S seconds pass.
//
//   node stall_client.mjs ws://127.0.0.1:PORT/ HOLD_S
import WebSocket from "ws";

const [url, holdS = "30"] = process.argv.slice(2);
const ws = new WebSocket(url, ["foxglove.websocket.v1"]);
ws.on("message", (data, isBinary) => {
  if (isBinary) return;
  const msg = JSON.parse(data.toString());
  if (msg.op !== "advertise") return;
  const subs = msg.channels.map((c) => ({ id: c.id, channelId: c.id }));
  ws.send(JSON.stringify({ op: "subscribe", subscriptions: subs }));
  process.stdout.write(`subscribed ${subs.length}\n`);
  ws._socket.pause(); // stop reading from now on
});
ws.on("error", (e) => {
  process.stdout.write(`error ${e.message}\n`);
  process.exit(1);
});
setTimeout(() => process.exit(0), Number(holdS) * 1000);
