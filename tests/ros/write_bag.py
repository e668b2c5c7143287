#!/usr/bin/python3
"""Writes a ROS 1 bag with Debian's python3-rosbag, an independent client of the bag format, for
tests/ros: the frames of a folder (frames.txt: "W H fx fy cx cy", then one line per frame
"stamp T_base_ee(16 values, row-major)"; rgb_NNNNN.u8 H*W*3 RGB bytes; depth_NNNNN.f32 H*W
float32 metres) as /camera/image_raw (rgb8), /camera/depth (32FC1), /camera/camera_info and /tf
(base -> tool0 at each frame's stamp).

usage: write_bag.py FOLDER BAG
"""
import sys

import numpy as np
import rosbag
import rospy
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage


def quaternion(R):
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
    q[i] = s / 4
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    return tuple(q)


def main(folder, bag_path):
    with open(folder + "/frames.txt") as f:
        head = f.readline().split()
        w, h = int(head[0]), int(head[1])
        fx, fy, cx, cy = (float(v) for v in head[2:6])
        frames = [[float(v) for v in line.split()] for line in f if line.strip()]
    with rosbag.Bag(bag_path, "w") as bag:
        for i, row in enumerate(frames):
            stamp = rospy.Time.from_sec(row[0])
            T = np.array(row[1:17]).reshape(4, 4)
            tf = TransformStamped()
            tf.header.stamp = stamp
            tf.header.frame_id = "base"
            tf.child_frame_id = "tool0"
            tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = T[:3, 3]
            q = quaternion(T[:3, :3])
            r = tf.transform.rotation
            r.x, r.y, r.z, r.w = q
            bag.write("/tf", TFMessage(transforms=[tf]), stamp)
            info = CameraInfo()
            info.header.stamp = stamp
            info.header.frame_id = "camera"
            info.width, info.height = w, h
            info.distortion_model = "plumb_bob"
            info.D = [0.0] * 5
            info.K = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
            info.P = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
            bag.write("/camera/camera_info", info, stamp)
            rgb = np.fromfile("%s/rgb_%05d.u8" % (folder, i), dtype=np.uint8)
            img = Image(height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w,
                        data=rgb.tobytes())
            img.header.stamp = stamp
            img.header.frame_id = "camera"
            bag.write("/camera/image_raw", img, stamp)
            depth = np.fromfile("%s/depth_%05d.f32" % (folder, i), dtype="<f4")
            d = Image(height=h, width=w, encoding="32FC1", is_bigendian=0, step=4 * w,
                      data=depth.tobytes())
            d.header = img.header
            bag.write("/camera/depth", d, stamp)
    print("write_bag.py: %d frames -> %s" % (len(frames), bag_path))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
