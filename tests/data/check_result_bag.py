#!/usr/bin/python3
"""Reads a lidvel OUT/result.bag back with python3-rosbag (not lidvel's writer) and checks what
docs/bags.md promises: per frame one corrected cloud, one ego-undistorted cloud, one marker set
starting with DELETEALL, one tracks table and one /tf map -> base_link, all at the same stamp,
with the documented fields and frame ids. Prints "frames N tracks M" and exits 0 when all hold.
"""
import sys
import collections

import rosbag
from visualization_msgs.msg import Marker

CLOUD_FIELDS = {
    "/lidvel/corrected": ["x", "y", "z", "intensity", "t", "track"],
    "/lidvel/ego_undistorted": ["x", "y", "z", "intensity", "t"],
}
TRACK_FIELDS = ["track_id", "class_id", "x", "y", "z", "yaw", "l", "w", "h", "vx", "vy", "vz",
                "cxx", "cxy", "cxz", "cyy", "cyz", "czz", "corrected"]


def fail(msg):
    print("check_result_bag: " + msg)
    sys.exit(1)


def main():
    path, world, base = sys.argv[1], "map", "base_link"
    per_stamp = collections.defaultdict(collections.Counter)
    tracks = 0
    with rosbag.Bag(path) as bag:
        for topic, msg, t in bag.read_messages():
            if topic == "/tf":
                for tr in msg.transforms:
                    if tr.header.frame_id != world or tr.child_frame_id != base:
                        fail("/tf %s -> %s, expected %s -> %s" % (tr.header.frame_id, tr.child_frame_id, world, base))
                    stamp = tr.header.stamp
            elif topic == "/lidvel/markers":
                if not msg.markers or msg.markers[0].action != Marker.DELETEALL:
                    fail("marker array at %s does not start with DELETEALL" % t)
                stamp = msg.markers[0].header.stamp
                for m in msg.markers[1:]:
                    if m.header.frame_id != world:
                        fail("marker frame %s" % m.header.frame_id)
            else:
                stamp = msg.header.stamp
                if msg.header.frame_id != world:
                    fail("%s frame_id %s, expected %s" % (topic, msg.header.frame_id, world))
                names = [f.name for f in msg.fields]
                want = CLOUD_FIELDS.get(topic, TRACK_FIELDS)
                if names != want:
                    fail("%s fields %s, expected %s" % (topic, names, want))
                if topic == "/lidvel/tracks":
                    tracks += msg.width
            if stamp != t:
                fail("%s stamp %s differs from its record time %s" % (topic, stamp, t))
            per_stamp[stamp.to_nsec()][topic] += 1
    want = {"/tf", "/lidvel/markers", "/lidvel/corrected", "/lidvel/ego_undistorted", "/lidvel/tracks"}
    for stamp, counts in per_stamp.items():
        if set(counts) != want or any(c != 1 for c in counts.values()):
            fail("frame at %d ns has %s, expected one message on each of %s" % (stamp, dict(counts), sorted(want)))
    print("frames %d tracks %d" % (len(per_stamp), tracks))


if __name__ == "__main__":
    main()
