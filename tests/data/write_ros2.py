#!/usr/bin/python3
"""Writes a lidvel dataset directory as a ROS 2 recording, with tools lidvel did not write.

The messages are those write_bag.py records (same stamps, record times, topics and options), turned
into their ROS 2 form (builtin_interfaces/Time, no Header.seq, CameraInfo's d k r p) and then:
- serialized to CDR by Foxglove's @foxglove/rosmsg2-serialization against the ROS 2 definitions
  in tests/node/ros2_msgs.mjs, and written to MCAP by the MCAP project's @mcap/core
  (tests/node/write_mcap.mjs, run with node), chunked and compressed (--compression), or
- for --storage sqlite3, the CDR blobs written into rosbag2's SQLite3 schema by Python's sqlite3.

OUT is a rosbag2 directory (metadata.yaml + OUT_0.mcap / OUT_0.db3, with --split also _1), or with
--single-file a lone .mcap. Usage: write_ros2.py DATASET OUT [--storage mcap|sqlite3] [write_bag.py
options].
"""
import base64
import json
import os
import sqlite3
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import genpy  # noqa: E402
import write_bag  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
NODE_DIR = os.path.join(HERE, "..", "node")
QOS_STATIC = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n    sec: 2147483647\n"
              "    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n"
              "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n")
QOS_DEFAULT = QOS_STATIC.replace("durability: 1", "durability: 2")


def ros2_type(t):
    pkg, name = t.split("/")
    return "%s/msg/%s" % (pkg, name)


def to_ros2(v, slot_type=None):
    """A genpy value as the plain value @foxglove/rosmsg2-serialization writes for ROS 2."""
    if isinstance(v, (genpy.Time, genpy.Duration)):
        return {"sec": int(v.secs), "nanosec": int(v.nsecs)}
    if isinstance(v, genpy.Message):
        out = {}
        for name, typ in zip(v.__slots__, v._slot_types):
            if v._type == "std_msgs/Header" and name == "seq":
                continue
            key = name.lower() if v._type == "sensor_msgs/CameraInfo" and name in ("D", "K", "R", "P") else name
            out[key] = to_ros2(getattr(v, name), typ)
        return out
    if isinstance(v, (bytes, bytearray)):
        return {"$bytes": base64.b64encode(bytes(v)).decode()}
    if isinstance(v, (list, tuple)):
        if slot_type and slot_type.startswith("uint8["):
            return {"$bytes": base64.b64encode(bytes(v)).decode()}
        return [to_ros2(x) for x in v]
    if hasattr(v, "item"):   # numpy scalars
        v = v.item()
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > 2 ** 53:
        return {"$big": str(v)}   # uint64 (Livox timebase): exact, as a BigInt in node
    return v


def main():
    ap = write_bag.arg_parser("output rosbag2 directory (or .mcap with --single-file)")
    ap.add_argument("--storage", default="mcap", choices=["mcap", "sqlite3"])
    ap.add_argument("--mcap-compression", default="zstd", choices=["zstd", "lz4", "none"])
    ap.add_argument("--chunk-size", type=int, default=1 << 20, help="MCAP chunk size in bytes")
    ap.add_argument("--single-file", action="store_true", help="write one .mcap file, no rosbag2 directory")
    ap.add_argument("--bad-schema", default="", help="bad input: this topic's MCAP schema gains a field its messages lack")
    a = ap.parse_args()
    out = a.bag
    epoch_ns = a.epoch * 1000000000
    nfiles = 1 if a.split is None else 2
    if a.single_file:
        files = [out]
    else:
        os.makedirs(out, exist_ok=False)
        stem = os.path.basename(os.path.normpath(out))
        files = [os.path.join(out, "%s_%d.%s" % (stem, i, "mcap" if a.storage == "mcap" else "db3")) for i in range(nfiles)]
    jsonl = out.rstrip("/") + ".messages.jsonl"
    topics = {}
    counts = {}
    t_min, t_max = None, None
    with open(jsonl, "w") as f:
        for rec_ns, topic, m in write_bag.messages(a):
            file_index = 0 if a.split is None or rec_ns < epoch_ns + write_bag.to_ns(a.split) else 1
            typ = ros2_type(m._type)
            topics[topic] = typ
            counts[topic] = counts.get(topic, 0) + 1
            t_min = rec_ns if t_min is None else min(t_min, rec_ns)
            t_max = rec_ns if t_max is None else max(t_max, rec_ns)
            f.write(json.dumps({"file": file_index, "log_time": str(rec_ns), "topic": topic, "type": typ,
                                "qos": QOS_STATIC if topic == "/tf_static" else QOS_DEFAULT, "msg": to_ros2(m)}) + "\n")
    cdr_out = out.rstrip("/") + ".cdr.jsonl" if a.storage == "sqlite3" else ""
    cmd = ["node", os.path.join(NODE_DIR, "write_mcap.mjs"), jsonl, "--compression", a.mcap_compression,
           "--chunk-size", str(a.chunk_size)]
    if a.bad_schema:
        cmd += ["--bad-schema", a.bad_schema]
    cmd += ["--cdr-out", cdr_out] if cdr_out else ["--out"] + files
    subprocess.run(cmd, check=True)
    os.remove(jsonl)
    if cdr_out:
        write_db3(files, cdr_out)
        os.remove(cdr_out)
    if not a.single_file:
        write_metadata(out, files, a.storage, topics, counts, t_min, t_max)


def write_db3(files, cdr_jsonl):
    dbs = []
    for p in files:
        db = sqlite3.connect(p)
        db.execute("CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL)")
        db.execute("INSERT INTO schema VALUES (4, 'humble')")
        db.execute("CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, "
                   "serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL)")
        db.execute("CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, "
                   "data BLOB NOT NULL)")
        db.execute("CREATE INDEX timestamp_idx ON messages (timestamp ASC)")
        dbs.append((db, {}))
    with open(cdr_jsonl) as f:
        for line in f:
            r = json.loads(line)
            db, ids = dbs[r["file"]]
            if r["topic"] not in ids:
                ids[r["topic"]] = len(ids) + 1
                db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', ?)", (ids[r["topic"]], r["topic"], r["type"], r["qos"]))
            db.execute("INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)",
                       (ids[r["topic"]], int(r["log_time"]), base64.b64decode(r["data"])))
    for db, _ in dbs:
        db.commit()
        db.close()


def write_metadata(out, files, storage, topics, counts, t_min, t_max):
    lines = ["rosbag2_bagfile_information:", "  version: 5", "  storage_identifier: %s" % storage,
             "  duration:", "    nanoseconds: %d" % (t_max - t_min), "  starting_time:",
             "    nanoseconds_since_epoch: %d" % t_min, "  message_count: %d" % sum(counts.values()),
             "  topics_with_message_count:"]
    for t in sorted(topics):
        lines += ["    - topic_metadata:", "        name: %s" % t, "        type: %s" % topics[t],
                  "        serialization_format: cdr", "        offered_qos_profiles: \"\"",
                  "      message_count: %d" % counts[t]]
    lines += ["  compression_format: \"\"", "  compression_mode: \"\"", "  relative_file_paths:"]
    lines += ["    - %s" % os.path.basename(p) for p in files]
    with open(os.path.join(out, "metadata.yaml"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
