// Independent Foxglove WebSocket client check of the OpenMaster live server: connects with the
// given subprotocol through @foxglove/ws-protocol's FoxgloveClient (over the `ws` package),
// subscribes to every advertised channel, decodes each message with a reader built from the
// channel's advertised ros2msg schema (@foxglove/rosmsg + @foxglove/rosmsg2-serialization),
// publishes JSON messages on client channels, and prints a JSON summary on stdout.
//
//   node foxglove_client.mjs ws://127.0.0.1:PORT foxglove.sdk.v1 MIN_PER_TOPIC TIMEOUT_MS \
//        [COMMANDS_JSON [REQUIRED_TOPICS [UNTIL_TRUE]]]
// COMMANDS_JSON: an array of messages to publish once the server is known, each
//   {"topic": "/openmaster/control", ...the message}; default: engage the right hand.
// REQUIRED_TOPICS: comma-separated topics that must reach MIN_PER_TOPIC messages before the run
//   ends (default: every advertised channel); every channel is subscribed and decoded either way.
// UNTIL_TRUE: "TOPIC:FIELD" — the run also waits (within TIMEOUT_MS) until a message on TOPIC
//   has the boolean FIELD true (an effect of the published commands, however late it comes).
// Per topic the summary has count, first, last, whether stamps were monotonic, decode errors and
// everTrue: the top-level boolean fields that were true in at least one message.
// The URL carries the session token when the client is to command (ws://…/?token=HEX); wss://
// URLs are verified against the system CAs plus NODE_EXTRA_CA_CERTS (a test CA).
// Environment: OM_ORIGIN=<origin> sends that Origin header (as a browser page of that origin
// would); OM_HOST_HEADER=<host:port> sends that Host (a DNS-rebound name); OM_FORCE_PUBLISH=1
// publishes the commands even when the server did not offer clientPublish (to see them refused).
import wsProtocol from "@foxglove/ws-protocol";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const [url, subprotocol, minArg, timeoutArg, commandsArg, requiredArg, untilArg] =
  process.argv.slice(2);
const minPerTopic = Number(minArg ?? 50);
const timeoutMs = Number(timeoutArg ?? 10000);
const commands = commandsArg
  ? JSON.parse(commandsArg)
  : [{ topic: "/openmaster/control", cmd: "engage", side: "right", from: subprotocol }];
const required = requiredArg ? requiredArg.split(",").filter((t) => t) : null;
const untilColon = (untilArg ?? "").lastIndexOf(":");
const until =
  untilColon > 0
    ? { topic: untilArg.slice(0, untilColon), field: untilArg.slice(untilColon + 1) }
    : null;

// The library checks the negotiated name against this constant; both names denote the same
// protocol, so set it to the one this run offers.
FoxgloveClient.SUPPORTED_SUBPROTOCOL = subprotocol;
const wsOptions = {};
if (process.env.OM_ORIGIN) wsOptions.origin = process.env.OM_ORIGIN;
if (process.env.OM_HOST_HEADER) wsOptions.headers = { Host: process.env.OM_HOST_HEADER };
const ws = new WebSocket(url, [subprotocol], wsOptions);
const client = new FoxgloveClient({ ws });

const channels = new Map(); // channel id → {topic, schemaName, reader}
const subs = new Map(); // subscription id → channel id
const topics = {}; // topic → {count, first, last, monotonic, lastTime, errors, everTrue}
let serverInfo = null;
const statuses = [];

const plain = (v) =>
  JSON.parse(
    JSON.stringify(v, (_k, x) =>
      typeof x === "bigint" ? Number(x) : ArrayBuffer.isView(x) ? Array.from(x) : x,
    ),
  );

function finish(code, error) {
  const out = {
    subprotocol: ws.protocol,
    serverInfo,
    error: error ?? null,
    statuses,
    channels: [...channels.values()].map((c) => ({ id: c.id, topic: c.topic, schemaName: c.schemaName })),
    topics,
  };
  process.stdout.write(JSON.stringify(out) + "\n");
  try {
    client.close();
  } catch {}
  process.exit(code);
}

let ending = false;
const timer = setTimeout(() => finish(1, "timeout"), timeoutMs);

function done() {
  if (channels.size === 0) return false;
  const need = required ?? [...channels.values()].map((c) => c.topic);
  for (const topic of need) {
    if ((topics[topic]?.count ?? 0) < minPerTopic) return false;
  }
  if (until && !topics[until.topic]?.everTrue[until.field]) return false;
  return true;
}

client.on("error", (e) => finish(1, `client error: ${e?.message ?? e}`));
client.on("serverInfo", (info) => {
  serverInfo = info;
  if (info.capabilities?.includes("clientPublish") || process.env.OM_FORCE_PUBLISH === "1") {
    const ids = new Map(); // topic → client channel id
    for (const { topic, ...msg } of commands) {
      if (!ids.has(topic)) ids.set(topic, client.advertise({ topic, encoding: "json", schemaName: "" }));
      client.sendMessage(ids.get(topic), new TextEncoder().encode(JSON.stringify(msg)));
    }
  }
});
client.on("status", (s) => statuses.push(s));
client.on("advertise", (list) => {
  for (const ch of list) {
    try {
      if (ch.encoding !== "cdr" || ch.schemaEncoding !== "ros2msg") {
        throw new Error(`unexpected encoding ${ch.encoding}/${ch.schemaEncoding}`);
      }
      const reader = new MessageReader(parse(ch.schema, { ros2: true }));
      channels.set(ch.id, { id: ch.id, topic: ch.topic, schemaName: ch.schemaName, reader });
      topics[ch.topic] = {
        count: 0, first: null, last: null, monotonic: true, lastTime: 0, errors: [], everTrue: {},
      };
      subs.set(client.subscribe(ch.id), ch.id);
    } catch (e) {
      finish(1, `advertise ${ch.topic}: ${e.message}`);
    }
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const ch = channels.get(subs.get(subscriptionId));
  if (!ch) return finish(1, `message for unknown subscription ${subscriptionId}`);
  const t = topics[ch.topic];
  try {
    const msg = plain(ch.reader.readMessage(data));
    const time = Number(timestamp);
    if (time < t.lastTime) t.monotonic = false;
    t.lastTime = time;
    if (t.count === 0) t.first = { time, msg };
    t.last = { time, msg };
    t.count += 1;
    for (const [k, v] of Object.entries(msg)) if (v === true) t.everTrue[k] = true;
  } catch (e) {
    t.errors.push(String(e.message));
  }
  if (!ending && done()) {
    // A moment more for the server's answers (status) to the published commands.
    ending = true;
    clearTimeout(timer);
    setTimeout(() => finish(0), 300);
  }
});
