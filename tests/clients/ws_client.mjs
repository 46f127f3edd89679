// Foxglove's own WebSocket client (@foxglove/ws-protocol's FoxgloveClient, over the `ws` package)
// against `lida foxglove`: subscribe to every advertised channel, decode each message with its
// channel's schema (protobuf through the advertised descriptors, JSON by parsing), until every
// wanted topic has come or the time is up. Prints one JSON summary.
//   node ws_client.mjs ws://127.0.0.1:PORT TIMEOUT_S TOPIC...
import { connect } from "node:net";
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const { FoxgloveClient } = wsProtocol; // a CommonJS package: its exports come as one object

// foxglove-sdk speaks the protocol as "foxglove.sdk.v1"; Foxglove's clients accept it.
const SUBPROTOCOL = "foxglove.sdk.v1";
const [url, timeoutS, ...wanted] = process.argv.slice(2);
const channels = new Map(); // subscription id -> { channel, decode }
const got = {};
const samples = {};
const failures = [];
let subprotocol = "";

function decoder(channel) {
  if (channel.encoding === "protobuf") {
    const bytes = Buffer.from(channel.schema, "base64");
    const root = protobuf.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(bytes));
    const type = root.lookupType(channel.schemaName);
    return (data) => type.toObject(type.decode(data), { longs: Number });
  }
  if (channel.encoding === "json") {
    const text = new TextDecoder();
    return (data) => JSON.parse(text.decode(data));
  }
  return () => {
    throw new Error(`encoding ${channel.encoding} is not protobuf or json`);
  };
}

// The bridge may still be starting: wait until its port takes a connection (until the deadline).
const deadline = Date.now() + Number(timeoutS) * 1000;
const { hostname, port } = new URL(url);
for (;;) {
  const up = await new Promise((resolve) => {
    const socket = connect(Number(port), hostname, () => {
      socket.end();
      resolve(true);
    });
    socket.on("error", () => resolve(false));
  });
  if (up || Date.now() > deadline) break;
  await new Promise((resolve) => setTimeout(resolve, 200));
}

const done = new Promise((resolve) => {
  const ws = new WebSocket(url, [SUBPROTOCOL]);
  ws.on("open", () => (subprotocol = ws.protocol));
  const client = new FoxgloveClient({ ws });
  const finish = () => {
    client.close();
    resolve();
  };
  const timer = setTimeout(finish, Math.max(0, deadline - Date.now()));
  client.on("error", (error) => failures.push(`client: ${error.message ?? error}`));
  client.on("advertise", (advertised) => {
    for (const channel of advertised) {
      const id = client.subscribe(channel.id);
      channels.set(id, { channel, decode: decoder(channel) });
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const entry = channels.get(subscriptionId);
    if (!entry) return;
    const topic = entry.channel.topic;
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    try {
      const value = entry.decode(bytes);
      got[topic] = (got[topic] ?? 0) + 1;
      if (!(topic in samples)) samples[topic] = { timestamp: Number(timestamp), value };
    } catch (error) {
      if (failures.length < 5) failures.push(`${topic}: ${error.message}`);
    }
    if (wanted.every((t) => t in got)) {
      clearTimeout(timer);
      finish();
    }
  });
});
await done;
const advertised = [...channels.values()].map((e) => ({
  topic: e.channel.topic,
  encoding: e.channel.encoding,
  schemaName: e.channel.schemaName,
}));
const wantedSamples = Object.fromEntries(wanted.filter((t) => t in samples).map((t) => [t, samples[t]]));
console.log(JSON.stringify({ subprotocol, advertised, got, failures, samples: wantedSamples }));
