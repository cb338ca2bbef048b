// Validates an MCAP file lidvel wrote, with the MCAP project's @mcap/core and Foxglove's ROS 2
// deserializer — what Foxglove itself opens a file with:
// - the stream reader walks every record from magic to magic, checking every CRC (chunks, data
//   section, summary);
// - the indexed reader opens it through its footer, summary and chunk indexes and reads every
//   message back (chunk CRCs checked);
// - every message decodes against its channel's schema (ros2msg, @foxglove/rosmsg2-serialization)
//   and consumes it exactly; every schema parses to the standard ROS 2 definition
//   (tests/node/ros2_msgs.mjs), constants aside.
// Prints "ok topic=count … frames F track_rows R points P" or exits 1 with the reason.
import fs from "node:fs";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import zstd from "@foxglove/wasm-zstd";
import lz4 from "@foxglove/wasm-lz4";
import { SchemaText } from "./ros2_msgs.mjs";

function Fail(why) {
  console.log("check_mcap: " + why);
  process.exit(1);
}

await zstd.isLoaded;
await lz4.isLoaded;
const decompressHandlers = {
  zstd: (buf, size) => zstd.decompress(buf, Number(size)),
  lz4: (buf, size) => lz4(buf, Number(size)),
};
const path = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(path));

// 1. Every record, every CRC.
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const seen = new Map();
for (let rec; (rec = stream.nextRecord()); ) seen.set(rec.type, (seen.get(rec.type) ?? 0) + 1);
if (!stream.done()) Fail(`the stream reader did not reach the closing magic (${stream.bytesRemaining()} bytes left)`);
for (const t of ["Header", "Schema", "Channel", "Message", "DataEnd", "Statistics", "ChunkIndex", "SummaryOffset", "Footer"])
  if (!seen.has(t)) Fail(`no ${t} record`);

// 2. Through the index.
const readable = { size: async () => BigInt(bytes.length), read: async (o, n) => bytes.subarray(Number(o), Number(o + n)) };
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
if (reader.header.profile !== "ros2") Fail(`profile '${reader.header.profile}', expected ros2`);

// 3. Schemas against the standard definitions.
const fieldsOf = (defs) => defs.map((d) => ({ name: d.name, fields: d.definitions.filter((f) => !f.isConstant).map((f) =>
  `${f.type}${f.isArray ? `[${f.arrayLength ?? ""}]` : ""} ${f.name}`) }));
const readers = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  if (!schema || schema.encoding !== "ros2msg" || ch.messageEncoding !== "cdr") Fail(`channel ${ch.topic}: not ros2msg/cdr`);
  const text = new TextDecoder().decode(schema.data);
  const mine = fieldsOf(parse(text, { ros2: true })), standard = fieldsOf(parse(SchemaText(schema.name), { ros2: true }));
  const key = (x) => JSON.stringify([...x].sort((a, b) => (a.name ?? "").localeCompare(b.name ?? "")));
  if (key(mine) !== key(standard)) Fail(`schema ${schema.name} of ${ch.topic} differs from the ROS 2 definition:\n${JSON.stringify(mine)}\n${JSON.stringify(standard)}`);
  readers.set(id, new MessageReader(parse(text, { ros2: true })));
}

// 4. Every message decodes.
const counts = new Map();
let trackRows = 0, points = 0, lastTime = -1n;
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const ch = reader.channelsById.get(m.channelId);
  let msg;
  try {
    msg = readers.get(m.channelId).readMessage(m.data);
  } catch (e) {
    Fail(`${ch.topic} message at ${m.logTime}: ${e}`);
  }
  if (m.logTime < lastTime) Fail("messages out of log-time order");
  lastTime = m.logTime;
  counts.set(ch.topic, (counts.get(ch.topic) ?? 0) + 1);
  if (ch.topic === "/lidvel/tracks") trackRows += msg.width;
  if (ch.topic === "/lidvel/corrected") {
    points += msg.width;
    if (msg.data.length !== msg.width * msg.point_step) Fail("corrected cloud: data length is not width × point_step");
  }
  if (ch.topic === "/lidvel/markers" && (msg.markers.length === 0 || msg.markers[0].action !== 3)) Fail("markers: DELETEALL first");
  if (ch.topic === "/tf" && msg.transforms[0].child_frame_id !== "base_link") Fail("/tf: not map → base_link");
}
const frames = counts.get("/lidvel/corrected") ?? 0;
for (const t of ["/tf", "/lidvel/ego_undistorted", "/lidvel/markers", "/lidvel/tracks"])
  if ((counts.get(t) ?? 0) !== frames) Fail(`${t}: ${counts.get(t) ?? 0} messages for ${frames} frames`);
if (reader.statistics && Number(reader.statistics.messageCount) !== [...counts.values()].reduce((a, b) => a + b, 0))
  Fail("statistics' message count differs from the messages read");
console.log(`ok ${[...counts].map(([t, n]) => `${t}=${n}`).join(" ")} frames ${frames} track_rows ${trackRows} points ${points}`);
