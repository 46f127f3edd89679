// Decode every message of an MCAP file with Foxglove's own MCAP reader (@mcap/core), each against
// its channel's schema: protobuf through the file's own descriptors (protobufjs), JSON parsed and
// validated against the channel's JSON Schema (Ajv, draft 2020-12, as the mind's schemas are written).
// Prints one JSON summary: counts per topic, schema names, and the first failures.
//   node mcap_decode.mjs FILE.mcap
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { decompress } from "fzstd";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import foxgloveSchemas from "@foxglove/schemas/jsonschema.js";
import Ajv2020 from "ajv/dist/2020.js";

class FileReadable {
  constructor(handle, size) {
    this.handle = handle;
    this.bytes = size;
  }
  async size() {
    return BigInt(this.bytes);
  }
  async read(offset, length) {
    const out = new Uint8Array(Number(length));
    await this.handle.read(out, 0, Number(length), Number(offset));
    return out;
  }
}

const path = process.argv[2];
const handle = await open(path, "r");
const { size } = await handle.stat();
const reader = await McapIndexedReader.Initialize({
  readable: new FileReadable(handle, size),
  decompressHandlers: { zstd: (data, decompressedSize) => decompress(data, new Uint8Array(Number(decompressedSize))) },
});

const ajv = new Ajv2020({ strict: false, allErrors: false });
const decoders = new Map(); // channel id -> (bytes) => object
const schemaNames = {};
const unknownFoxglove = new Set();
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  schemaNames[channel.topic] = schema ? `${schema.encoding}:${schema.name}` : "none";
  if (schema?.name.startsWith("foxglove.") && !(schema.name.slice("foxglove.".length) in foxgloveSchemas)) {
    unknownFoxglove.add(schema.name);
  }
  if (channel.messageEncoding === "protobuf") {
    const root = protobuf.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(schema.data));
    const type = root.lookupType(schema.name);
    decoders.set(id, (bytes) => type.toObject(type.decode(bytes)));
  } else if (channel.messageEncoding === "json") {
    const text = new TextDecoder();
    const validate =
      schema?.encoding === "jsonschema"
        ? ajv.compile(JSON.parse(text.decode(schema.data)))
        : () => true;
    decoders.set(id, (bytes) => {
      const value = JSON.parse(text.decode(bytes));
      if (!validate(value)) throw new Error(ajv.errorsText(validate.errors));
      return value;
    });
  } else {
    decoders.set(id, () => {
      throw new Error(`message encoding ${channel.messageEncoding} is not protobuf or json`);
    });
  }
}

let messages = 0;
let decoded = 0;
const failures = [];
const byTopic = {};
for await (const message of reader.readMessages()) {
  messages += 1;
  const topic = reader.channelsById.get(message.channelId).topic;
  try {
    decoders.get(message.channelId)(message.data);
    decoded += 1;
    byTopic[topic] = (byTopic[topic] ?? 0) + 1;
  } catch (error) {
    if (failures.length < 5) failures.push(`${topic}: ${error.message}`);
  }
}
await handle.close();
console.log(JSON.stringify({ messages, decoded, failures, byTopic, schemaNames, unknownFoxglove: [...unknownFoxglove] }));
