// A Foxglove WebSocket client built only from Foxglove's npm packages: @foxglove/ws-protocol's FoxgloveClient
// connects, lists the channels, subscribes to every one, and decodes each message with
// @foxglove/rosmsg2-serialization against the schema the server advertised (parsed by @foxglove/rosmsg).
// It also asks for the parameters, tries to change one (the server is read-only) and keeps the server times.
//
//   node live_client.cjs URL SECONDS [stall | topics=/a,/b,...] > lines.jsonl
//
// With `stall` it subscribes to everything and then stops reading its socket (a client that does not keep up,
// or whose network went away): the server must drop its frames, never wait for it. With `topics=...` it
// subscribes only to those channels (what a layout's panels would ask for).
// Prints one JSON object a line: {"kind":"serverInfo"|"channel"|"message"|"time"|"parameters"|"end", ...}.
// Ends after SECONDS of wall time, or with status 1 if the connection fails or closes early.
"use strict";

const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const { parse } = require("@foxglove/rosmsg");
const WebSocket = require("ws");

const [url, seconds, mode] = [process.argv[2], Number(process.argv[3] || "5"), process.argv[4] || ""];
const only = mode.startsWith("topics=") ? new Set(mode.slice("topics=".length).split(",")) : null;

function plain(value) {
  // typed arrays -> arrays, bigint -> string: JSON for the test to compare with the bag
  return JSON.stringify(value, (_key, v) => {
    if (typeof v === "bigint") return v.toString();
    if (ArrayBuffer.isView(v) && !(v instanceof DataView)) return Array.from(v);
    return v;
  });
}

const out = (obj) => process.stdout.write(plain(obj) + "\n");
// The Foxglove SDK's server speaks "foxglove.sdk.v1", the same protocol as ws-protocol's "foxglove.websocket.v1"
// under its new name; FoxgloveClient leaves the choice to the socket, which offers both.
const SUBPROTOCOLS = ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL];
const socket = new WebSocket(url, SUBPROTOCOLS);
const client = new FoxgloveClient({ ws: socket });
const channels = new Map(); // subscription id -> {topic, reader}
let done = false;
let askedSet = false;

client.on("error", (err) => {
  process.stderr.write(`live_client: ${err && err.message ? err.message : err}\n`);
  process.exit(1);
});
client.on("close", () => {
  if (!done) {
    process.stderr.write("live_client: the server closed the connection\n");
    process.exit(1);
  }
});
client.on("serverInfo", (info) => {
  out({ kind: "serverInfo", name: info.name, capabilities: info.capabilities, encodings: info.supportedEncodings });
  if (info.capabilities.includes("parameters")) client.getParameters([], "all");
});
client.on("advertise", (list) => {
  for (const ch of list) {
    if (only && !only.has(ch.topic)) continue;
    out({ kind: "channel", topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName,
          schemaEncoding: ch.schemaEncoding, schema: ch.schema });
    let reader = null;
    try {
      reader = new MessageReader(parse(ch.schema, { ros2: true }));
    } catch (err) {
      out({ kind: "schemaError", topic: ch.topic, error: String(err) });
      continue;
    }
    channels.set(client.subscribe(ch.id), { topic: ch.topic, reader });
  }
  if (mode === "stall" && socket._socket) {
    socket._socket.pause(); // read nothing more: the server's writes back up in its TCP buffers
    out({ kind: "stalled" });
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const ch = channels.get(subscriptionId);
  if (!ch) return;
  out({ kind: "message", topic: ch.topic, logTime: timestamp, msg: ch.reader.readMessage(data) });
});
client.on("time", ({ timestamp }) => out({ kind: "time", timestamp }));
client.on("parameterValues", ({ parameters, id }) => {
  out({ kind: "parameters", id: id || "", parameters });
  if (!askedSet && parameters.length) {
    askedSet = true; // a client tries to change the first parameter: the server answers with the value in force
    const p = parameters[0];
    client.setParameters([{ name: p.name, value: typeof p.value === "number" ? p.value + 1 : "changed" }], "set");
  }
});

setTimeout(() => {
  done = true;
  out({ kind: "end", subscriptions: channels.size });
  client.close();
  setTimeout(() => process.exit(0), 200);
}, seconds * 1000);
