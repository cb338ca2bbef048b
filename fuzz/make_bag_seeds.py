#!/usr/bin/python3
"""Tiny ROS 1 bags for fuzz/corpus/bag (fuzz_bag's seeds), written with python3-rosbag: two Livox
CustomMsg frames of 40 points, an Odometry pose stream, /tf_static, and one PointCloud2 variant
with a per-point time field. Usage: make_bag_seeds.py OUT_DIR"""
import os
import struct
import sys

import genpy
import genpy.dynamic
import rosbag
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

HERE = os.path.dirname(os.path.abspath(__file__))
MSG_DIR = os.path.join(HERE, "..", "src", "io", "livox_msg")


def livox():
    sep = "=" * 80 + "\n"
    main = open(os.path.join(MSG_DIR, "CustomMsg.msg")).read()
    point = open(os.path.join(MSG_DIR, "CustomPoint.msg")).read()
    text = main + "\n" + sep + "MSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n\n" + sep + \
        "MSG: livox_ros_driver/CustomPoint\n" + point
    m = genpy.dynamic.generate_dynamic("livox_ros_driver/CustomMsg", text)
    return m["livox_ros_driver/CustomMsg"], m["livox_ros_driver/CustomPoint"]


def tf_static(stamp):
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = "base_link"
    t.child_frame_id = "livox_frame"
    t.transform.rotation.w = 1.0
    t.transform.translation.z = 1.8
    return TFMessage(transforms=[t])


def odometry(t_ns):
    m = Odometry()
    m.header.stamp = genpy.Time(t_ns // 10**9, t_ns % 10**9)
    m.header.frame_id = "map"
    m.child_frame_id = "base_link"
    m.pose.pose.position.x = (t_ns - 1700000000 * 10**9) * 1e-9 * 5.0
    m.pose.pose.orientation.w = 1.0
    return m


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    t0 = 1700000000 * 10**9
    CustomMsg, CustomPoint = livox()
    for name, kind in (("livox.bag", "livox"), ("pc2.bag", "pc2")):
        with rosbag.Bag(os.path.join(out, name), "w") as b:
            stamp = genpy.Time(t0 // 10**9, t0 % 10**9)
            b.write("/tf_static", tf_static(stamp), stamp)
            for i in range(4):
                t = t0 + i * 50 * 10**6
                b.write("/ins/odometry", odometry(t), genpy.Time(t // 10**9, t % 10**9))
            for k in range(2):
                tk = t0 + k * 100 * 10**6
                hdr = Header(seq=k, stamp=genpy.Time(tk // 10**9, tk % 10**9), frame_id="livox_frame")
                if kind == "livox":
                    m = CustomMsg(header=hdr, timebase=tk, point_num=40, lidar_id=0, rsvd=[0, 0, 0],
                                  points=[CustomPoint(offset_time=j * 2000000, x=10.0 + 0.1 * j, y=0.05 * j, z=0.5,
                                                      reflectivity=50, tag=0, line=j % 6) for j in range(40)])
                    b.write("/livox/lidar", m, hdr.stamp)
                else:
                    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                              for i, n in enumerate(("x", "y", "z", "intensity", "time"))]
                    data = b"".join(struct.pack("<5f", 10.0 + 0.1 * j, 0.05 * j, 0.5, 50.0, j * 0.002) for j in range(40))
                    m = PointCloud2(header=hdr, height=1, width=40, fields=fields, is_bigendian=False, point_step=20,
                                    row_step=800, data=data, is_dense=True)
                    b.write("/velodyne_points", m, hdr.stamp)


if __name__ == "__main__":
    main()
