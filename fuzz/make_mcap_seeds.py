#!/usr/bin/python3
"""Tiny ROS 2 MCAP files for fuzz/corpus/mcap (fuzz_mcap's seeds), written with the tests' node
writer (tests/node/write_mcap.mjs: @foxglove/rosmsg2-serialization + @mcap/core): two Livox
CustomMsg frames of 30 points, a PointCloud2 frame with a per-point time, Odometry poses,
/tf_static, a 4×2 bgr8 Image with its CameraInfo and an Imu sample; chunks zstd, lz4 and
uncompressed. Usage: make_mcap_seeds.py OUT_DIR"""
import base64
import json
import os
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
EPOCH = 1700000000 * 10**9


def header(ns, frame):
    return {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": frame}


def b64(b):
    return {"$bytes": base64.b64encode(b).decode()}


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    msgs = []
    tf = {"transforms": [{"header": header(EPOCH, "base_link"), "child_frame_id": c,
                          "transform": {"translation": {"x": 0, "y": 0, "z": 1.8}, "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}}}
                         for c in ("livox_frame", "camera_optical")]}
    msgs.append((EPOCH, "/tf_static", "tf2_msgs/msg/TFMessage", tf))
    for k in range(2):
        t0 = EPOCH + k * 10**8
        pts = [{"offset_time": i * 3000000, "x": 10.0 + i * 0.1, "y": -1.0 + 0.05 * i, "z": 0.2, "reflectivity": 20,
                "tag": 0, "line": i % 6} for i in range(30)]
        msgs.append((t0 + 10**8, "/livox/lidar", "livox_ros_driver2/msg/CustomMsg",
                     {"header": header(t0, "livox_frame"), "timebase": {"$big": str(t0)}, "point_num": 30, "lidar_id": 0,
                      "rsvd": b64(bytes(3)), "points": pts}))
        img = header(t0, "camera_optical")
        msgs.append((t0 + 2 * 10**7, "/camera/image_raw", "sensor_msgs/msg/Image",
                     {"header": img, "height": 2, "width": 4, "encoding": "bgr8", "is_bigendian": 0, "step": 12,
                      "data": b64(bytes(range(24)))}))
        msgs.append((t0 + 2 * 10**7, "/camera/camera_info", "sensor_msgs/msg/CameraInfo",
                     {"header": img, "height": 2, "width": 4, "distortion_model": "plumb_bob", "d": [0.0] * 5,
                      "k": [3, 0, 2, 0, 3, 1, 0, 0, 1], "r": [1, 0, 0, 0, 1, 0, 0, 0, 1], "p": [3, 0, 2, 0, 0, 3, 1, 0, 0, 0, 1, 0],
                      "binning_x": 0, "binning_y": 0, "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False}}))
    data = b"".join(struct.pack("<ffffI", 5.0 + i, 1.0, 0.0, 7.0, i * 1000000) for i in range(8))
    fields = [{"name": n, "offset": 4 * j, "datatype": 7 if n != "offset_time" else 6, "count": 1}
              for j, n in enumerate(["x", "y", "z", "intensity", "offset_time"])]
    msgs.append((EPOCH + 3 * 10**8, "/points", "sensor_msgs/msg/PointCloud2",
                 {"header": header(EPOCH + 2 * 10**8, "livox_frame"), "height": 1, "width": 8, "fields": fields, "is_bigendian": False,
                  "point_step": 20, "row_step": 160, "data": b64(data), "is_dense": True}))
    for i in range(5):
        t = EPOCH - 10**8 + i * 10**8
        pose = {"pose": {"position": {"x": i * 0.6, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}, "covariance": [0.0] * 36}
        twist = {"twist": {"linear": {"x": 6, "y": 0, "z": 0}, "angular": {"x": 0, "y": 0, "z": 0}}, "covariance": [0.0] * 36}
        msgs.append((t, "/ins/odometry", "nav_msgs/msg/Odometry",
                     {"header": header(t, "map"), "child_frame_id": "base_link", "pose": pose, "twist": twist}))
    q = {"x": 0, "y": 0, "z": 0, "w": 1}
    v = {"x": 0.01, "y": 0, "z": 1.0}
    msgs.append((EPOCH, "/livox/imu", "sensor_msgs/msg/Imu",
                 {"header": header(EPOCH, "livox_frame"), "orientation": q, "orientation_covariance": [0.0] * 9,
                  "angular_velocity": v, "angular_velocity_covariance": [0.0] * 9, "linear_acceleration": v,
                  "linear_acceleration_covariance": [0.0] * 9}))
    msgs.sort(key=lambda m: m[0])
    jsonl = os.path.join(out, "seed.jsonl")
    with open(jsonl, "w") as f:
        for t, topic, typ, m in msgs:
            f.write(json.dumps({"file": 0, "log_time": str(t), "topic": topic, "type": typ, "qos": "", "msg": m}) + "\n")
    node = os.path.join(HERE, "..", "tests", "node", "write_mcap.mjs")
    for comp in ("zstd", "lz4", "none"):
        subprocess.run(["node", node, jsonl, "--compression", comp, "--chunk-size", "4096", "--out",
                        os.path.join(out, "seed_%s.mcap" % comp)], check=True)
    os.remove(jsonl)


if __name__ == "__main__":
    main()
