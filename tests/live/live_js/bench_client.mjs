// Live-view clients for the stalled-client bench (scripts/bench, section "live"):
//
//   node bench_client.mjs read  ws://127.0.0.1:PORT SECONDS
//     @foxglove/ws-protocol's FoxgloveClient subscribes to every advertised channel and reads
//     (and counts) every message until the server closes or SECONDS pass.
//   node bench_client.mjs stall ws://127.0.0.1:PORT SECONDS
//     A raw TCP client: the WebSocket handshake (foxglove.websocket.v1), reads frames only until
//     the advertise, subscribes to every channel in one masked text frame, then never reads
//     again (socket paused: the kernel's receive buffer fills, then the TCP window closes and
//     the server's backlog for this client grows until it drops frames). Held for SECONDS.
//
// Prints one JSON line: {mode, channels, messages, bytes, seconds}.
import net from "node:net";
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const [mode, url, secondsArg] = process.argv.slice(2);
const seconds = Number(secondsArg ?? 60);
const started = Date.now();
const out = { mode, channels: 0, messages: 0, bytes: 0, seconds: 0 };
const finish = (code) => {
  out.seconds = (Date.now() - started) / 1000;
  process.stdout.write(JSON.stringify(out) + "\n");
  process.exit(code);
};
setTimeout(() => finish(0), seconds * 1000);
process.on("SIGTERM", () => finish(0)); // scripts/bench ends a client when its session ends

if (mode === "read") {
  const { FoxgloveClient } = wsProtocol;
  FoxgloveClient.SUPPORTED_SUBPROTOCOL = "foxglove.websocket.v1";
  const client = new FoxgloveClient({ ws: new WebSocket(url, ["foxglove.websocket.v1"]) });
  client.on("advertise", (list) => {
    for (const ch of list) {
      client.subscribe(ch.id);
      out.channels += 1;
    }
  });
  client.on("message", ({ data }) => {
    out.messages += 1;
    out.bytes += data.byteLength;
  });
  client.on("close", () => finish(0));
  client.on("error", (e) => {
    out.error = String(e?.message ?? e);
    finish(1);
  });
} else if (mode === "stall") {
  const u = new URL(url);
  const sock = net.connect(Number(u.port), u.hostname);
  let buf = Buffer.alloc(0);
  let upgraded = false;
  let subscribed = false;
  let text = null; // the pieces of a fragmented text message
  const subscribe = (ids) => {
    const text = Buffer.from(
      JSON.stringify({ op: "subscribe", subscriptions: ids.map((id) => ({ id, channelId: id })) }),
    );
    const head =
      text.length < 126
        ? Buffer.from([0x81, 0x80 | text.length])
        : Buffer.from([0x81, 0x80 | 126, text.length >> 8, text.length & 0xff]);
    const mask = Buffer.from([0x12, 0x34, 0x56, 0x78]);
    const body = Buffer.from(text.map((b, i) => b ^ mask[i % 4]));
    sock.write(Buffer.concat([head, mask, body]));
    subscribed = true;
    out.channels = ids.length;
    sock.pause(); // from here on nothing is read
  };
  sock.on("connect", () => {
    sock.write(
      `GET / HTTP/1.1\r\nHost: ${u.host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n` +
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
        "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n",
    );
  });
  sock.on("data", (chunk) => {
    if (subscribed) return;
    out.bytes += chunk.length;
    buf = Buffer.concat([buf, chunk]);
    if (!upgraded) {
      const end = buf.indexOf("\r\n\r\n");
      if (end < 0) return;
      if (!buf.subarray(0, 12).toString().startsWith("HTTP/1.1 101")) {
        out.error = `handshake refused: ${buf.subarray(0, end).toString()}`;
        finish(1);
      }
      upgraded = true;
      buf = buf.subarray(end + 4);
    }
    // Unmasked server frames: FIN/opcode, 7-bit length or 126 (+16 bit) or 127 (+64 bit).
    while (buf.length >= 2 && !subscribed) {
      let len = buf[1] & 0x7f;
      let off = 2;
      if (len === 126) {
        if (buf.length < 4) return;
        len = buf.readUInt16BE(2);
        off = 4;
      } else if (len === 127) {
        if (buf.length < 10) return;
        len = Number(buf.readBigUInt64BE(2));
        off = 10;
      }
      if (buf.length < off + len) return;
      const fin = (buf[0] & 0x80) !== 0;
      const opcode = buf[0] & 0x0f;
      const payload = buf.subarray(off, off + len);
      buf = buf.subarray(off + len);
      // A text message may come fragmented (the server writes long ones in pieces): opcode 1,
      // then continuation frames (opcode 0) up to the one with FIN set.
      if (opcode === 1) text = [payload];
      else if (opcode === 0 && text !== null) text.push(payload);
      else continue;
      if (!fin) continue;
      const msg = JSON.parse(Buffer.concat(text).toString());
      text = null;
      if (msg.op === "advertise") subscribe(msg.channels.map((c) => c.id));
    }
  });
  sock.on("error", (e) => {
    out.error = String(e?.message ?? e);
    finish(1);
  });
} else {
  process.stderr.write("usage: node bench_client.mjs read|stall ws://HOST:PORT SECONDS\n");
  process.exit(2);
}
