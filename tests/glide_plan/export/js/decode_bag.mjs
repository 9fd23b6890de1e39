// Decodes every message of an MCAP file with Foxglove's libraries, from the schemas the
// file embeds, and prints them as JSON: {"topic": [{"log_time_ns", "schema", "message"}]}.
// Usage: node decode_bag.mjs BAG.mcap
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const reader = new McapStreamReader({ validateCrcs: true });
reader.append(new Uint8Array(readFileSync(process.argv[2])));

const schemas = new Map();
const channels = new Map();
const out = {};
for (let record; (record = reader.nextRecord()) !== undefined; ) {
  if (record.type === "Schema") {
    if (record.encoding !== "ros2msg") throw new Error(`schema encoding ${record.encoding}`);
    const text = new TextDecoder().decode(record.data);
    schemas.set(record.id, { name: record.name, reader: new MessageReader(parse(text, { ros2: true })) });
  } else if (record.type === "Channel") {
    if (record.messageEncoding !== "cdr") throw new Error(`message encoding ${record.messageEncoding}`);
    channels.set(record.id, { topic: record.topic, schema: schemas.get(record.schemaId) });
  } else if (record.type === "Message") {
    const channel = channels.get(record.channelId);
    const message = channel.schema.reader.readMessage(record.data);
    (out[channel.topic] ??= []).push({
      log_time_ns: record.logTime.toString(),
      schema: channel.schema.name,
      message,
    });
  }
}
if (!reader.done()) throw new Error("the file ends in the middle of a record");
const plain = (_key, value) =>
  typeof value === "bigint"
    ? Number(value)
    : ArrayBuffer.isView(value)
      ? Array.from(value)
      : value;
process.stdout.write(JSON.stringify(out, plain));
