// Writes the messages of a JSON-lines file (tests/data/write_ros2.py) as ROS 2 CDR with Foxglove's
// @foxglove/rosmsg2-serialization, into MCAP files with @mcap/core (chunked, compressed with zstd
// from @foxglove/wasm-zstd or lz4 frames from lz4js), or, with --cdr-out, the CDR blobs as JSON
// lines for an SQLite3 writer.
//   node write_mcap.mjs IN.jsonl [--compression zstd|lz4|none] [--chunk-size N] [--bad-schema TOPIC]
//                      (--out F0.mcap [F1.mcap] | --cdr-out F)
import fs from "node:fs";
import readline from "node:readline";
import { McapWriter } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageWriter } from "@foxglove/rosmsg2-serialization";
import zstd from "@foxglove/wasm-zstd";
import lz4 from "lz4js";
import { SchemaText } from "./ros2_msgs.mjs";

const args = process.argv.slice(2);
const input = args[0];
let compression = "zstd", chunkSize = 1 << 20, outs = [], cdrOut = "", badSchema = "";
for (let i = 1; i < args.length; ++i) {
  if (args[i] === "--compression") compression = args[++i];
  else if (args[i] === "--chunk-size") chunkSize = Number(args[++i]);
  else if (args[i] === "--cdr-out") cdrOut = args[++i];
  else if (args[i] === "--bad-schema") badSchema = args[++i];
  else if (args[i] === "--out") while (i + 1 < args.length && !args[i + 1].startsWith("--")) outs.push(args[++i]);
}

// {"$bytes": base64} → Uint8Array; {"$big": "digits"} → BigInt.
function Revive(v) {
  if (Array.isArray(v)) return v.map(Revive);
  if (v && typeof v === "object") {
    if ("$bytes" in v) return new Uint8Array(Buffer.from(v.$bytes, "base64"));
    if ("$big" in v) return BigInt(v.$big);
    const o = {};
    for (const [k, x] of Object.entries(v)) o[k] = Revive(x);
    return o;
  }
  return v;
}

const serializers = new Map();
function Serializer(type) {
  if (!serializers.has(type)) serializers.set(type, new MessageWriter(parse(SchemaText(type), { ros2: true })));
  return serializers.get(type);
}

function FileWritable(path) {
  const fd = fs.openSync(path, "w");
  let pos = 0n;
  return {
    fd,
    position: () => pos,
    write: async (buf) => {
      fs.writeSync(fd, buf);
      pos += BigInt(buf.length);
    },
  };
}

await zstd.isLoaded;
const compressChunk =
  compression === "none" ? undefined
  : compression === "zstd" ? (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) })
  : (data) => ({ compression: "lz4", compressedData: new Uint8Array(lz4.compress(data)) });

const writers = [];
for (const path of outs) {
  const w = FileWritable(path);
  const writer = new McapWriter({ writable: w, useChunks: true, chunkSize, compressChunk });
  await writer.start({ profile: "ros2", library: "@mcap/core (lidvel tests)" });
  writers.push({ writer, w, channels: new Map(), seq: 0 });
}
const cdr = cdrOut ? fs.openSync(cdrOut, "w") : null;

const lines = readline.createInterface({ input: fs.createReadStream(input), crlfDelay: Infinity });
for await (const line of lines) {
  if (!line) continue;
  const r = JSON.parse(line);
  const data = Serializer(r.type).writeMessage(Revive(r.msg));
  if (cdr !== null) {
    fs.writeSync(cdr, JSON.stringify({ file: r.file, log_time: r.log_time, topic: r.topic, type: r.type, qos: r.qos,
                                       data: Buffer.from(data).toString("base64") }) + "\n");
    continue;
  }
  const f = writers[r.file];
  if (!f.channels.has(r.topic)) {
    // --bad-schema TOPIC (bad input): that channel's schema gains a field its messages do not have.
    const text = (r.topic === badSchema ? "uint32 extra\n" : "") + SchemaText(r.type);
    const schemaId = await f.writer.registerSchema({ name: r.type, encoding: "ros2msg", data: new TextEncoder().encode(text) });
    const id = await f.writer.registerChannel({ topic: r.topic, schemaId, messageEncoding: "cdr",
                                                metadata: new Map([["offered_qos_profiles", r.qos]]) });
    f.channels.set(r.topic, id);
  }
  const t = BigInt(r.log_time);
  await f.writer.addMessage({ channelId: f.channels.get(r.topic), sequence: f.seq++, logTime: t, publishTime: t, data });
}
for (const f of writers) {
  await f.writer.end();
  fs.closeSync(f.w.fd);
}
if (cdr !== null) fs.closeSync(cdr);
