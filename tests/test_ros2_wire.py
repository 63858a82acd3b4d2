"""ROS 2 wire format without ROS: type hashes and key expressions against published values (rmw_zenoh's
docs/design.md, REP-2016 hashes), CDR through rosbags, the 33-byte attachment, and decoders that turn bad
bytes into one DecodeError."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

pytest.importorskip("rosbags")

from app.ros2 import keys  # noqa: E402
from app.ros2 import types as rt  # noqa: E402
from app.ros2.keys import Attachment, Qos, TopicNameError  # noqa: E402

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"


# -- hashes and names


@pytest.mark.parametrize(("msg_type", "expected"), [
    (rt.TWIST, "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"),
    (rt.ODOMETRY, "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"),
    (rt.IMAGE, "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47"),
    (rt.STRING, STRING_HASH),
])
def test_jazzy_type_hashes_match_the_published_values(msg_type, expected):
    assert rt.type_hash(msg_type, "jazzy") == expected


def test_humble_has_no_type_hash():
    assert rt.type_hash(rt.TWIST, "humble") == "TypeHashNotSupported"
    with pytest.raises(ValueError, match="distro"):
        rt.type_hash(rt.TWIST, "rolling")
    with pytest.raises(ValueError, match="unknown message type"):
        rt.type_hash("geometry_msgs/msg/Twisty")


def test_dds_type_names():
    assert rt.dds_type_name(rt.TWIST) == "geometry_msgs::msg::dds_::Twist_"
    assert rt.dds_type_name(rt.COMPRESSED_IMAGE) == "sensor_msgs::msg::dds_::CompressedImage_"
    with pytest.raises(ValueError):
        rt.dds_type_name("Twist")


# -- keys


def test_rmw_zenoh_keys_of_the_design_document():
    dds = rt.dds_type_name(rt.STRING)
    assert keys.rmw_zenoh_key(0, "/chatter", dds, rt.type_hash(rt.STRING)) == f"0/chatter/{dds}/{STRING_HASH}"
    assert keys.rmw_zenoh_key(0, "chatter", dds, STRING_HASH, namespace="/robot1") == (
        f"0/robot1/chatter/{dds}/{STRING_HASH}")
    # an absolute name ignores the namespace; slashes at either end are stripped
    assert keys.rmw_zenoh_key(3, "/cmd_vel/", "t", "TypeHashNotSupported", namespace="/robot1") == (
        "3/cmd_vel/t/TypeHashNotSupported")


def test_bridge_keys():
    assert keys.bridge_key("/cmd_vel") == "cmd_vel"
    assert keys.bridge_key("/cmd_vel", "bot1") == keys.bridge_key("cmd_vel", "/bot1/") == "bot1/cmd_vel"
    assert keys.bridge_key("/a/b/c") == "a/b/c"


@pytest.mark.parametrize(("name", "match"), [
    ("", "empty"), ("/", "empty"), ("/a//b", "empty segment"), ("/1abc", "digit"), ("/cmd vel", "letters"),
    ("/a*b", "letters"), ("/odom$", "letters"), ("~/x", "not supported"), ("/{ns}/x", "not supported"),
    ("/a__b", "__"),
])
def test_bad_topic_names_are_refused_with_the_rule(name, match):
    with pytest.raises(TopicNameError, match=match):
        keys.resolve_topic(name)


def test_bad_domain_and_namespace():
    with pytest.raises(ValueError, match="domain_id"):
        keys.rmw_zenoh_key(-1, "/x", "t", "h")
    with pytest.raises(ValueError, match="domain_id"):
        keys.rmw_zenoh_key(True, "/x", "t", "h")
    with pytest.raises(TopicNameError, match="namespace"):
        keys.bridge_key("/x", "bot 1")


# -- liveliness tokens: the design document's examples, field by field


def test_liveliness_tokens_of_the_design_document():
    dds = rt.dds_type_name(rt.STRING)
    assert keys.node_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "listener") == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener")
    assert keys.entity_token("MS", 2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, 10, "listener", "/chatter", dds,
                             STRING_HASH, Qos(depth=10)) == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
        f"{STRING_HASH}/::,10:,:,:,,")
    assert keys.entity_token("MP", 2, "8b20917502ee955ac4476e0266340d5c", 0, 10, "talker", "/chatter", dds,
                             STRING_HASH, Qos(depth=7)) == (
        "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/"
        f"{STRING_HASH}/::,7:,:,:,,")


def test_liveliness_tokens_mangle_namespaces_and_qos():
    token = keys.entity_token("MP", 0, "z", 0, 3, "tt", "cmd_vel", "geometry_msgs::msg::dds_::Twist_", "h",
                              keys.SENSOR_QOS, namespace="/bot1/arm")
    assert token == ("@ros2_lv/0/z/0/3/MP/%/%bot1%arm/tt/%bot1%arm%cmd_vel/geometry_msgs::msg::dds_::Twist_/h/"
                     "2::,5:,:,:,,")
    assert Qos(depth=keys.RMW_ZENOH_DEFAULT_DEPTH).keyexpr() == "::,:,:,:,,"
    with pytest.raises(ValueError, match="MP"):
        keys.entity_token("SS", 0, "z", 0, 1, "tt", "/x", "t", "h")
    with pytest.raises(TopicNameError, match="node name"):
        keys.node_token(0, "z", 0, "target-tracker")


# -- attachment


def test_attachment_round_trip_and_layout():
    gid = bytes(range(16))
    att = Attachment(seq=7, timestamp_ns=1_700_000_000_123_456_789, gid=gid)
    raw = att.pack()
    assert len(raw) == 33
    assert raw == struct.pack("<qq", 7, 1_700_000_000_123_456_789) + b"\x10" + gid
    assert Attachment.parse(raw) == att
    assert Attachment.parse(memoryview(raw)) == att


@pytest.mark.parametrize("raw", [b"", b"\x00" * 32, b"\x00" * 34, struct.pack("<qqB16s", 1, 2, 15, bytes(16))])
def test_attachment_parse_rejects_wrong_sizes(raw):
    with pytest.raises(ValueError):
        Attachment.parse(raw)


def test_attachment_pack_rejects_a_short_gid():
    with pytest.raises(ValueError, match="16"):
        Attachment(1, 2, b"short").pack()


# -- CDR


def test_twist_cdr_is_52_bytes_with_the_little_endian_header():
    data = rt.encode(rt.TWIST, rt.make_twist(0.5, -0.25))
    assert len(data) == 52
    assert data[:4] == b"\x00\x01\x00\x00"
    assert struct.unpack_from("<6d", data, 4) == (0.5, 0.0, 0.0, 0.0, 0.0, -0.25)
    assert rt.decode_value(rt.TWIST, data) == rt.Velocity(vx=0.5, vy=0.0, wz=-0.25)


@pytest.mark.parametrize("distro", ["humble", "jazzy"])
def test_odometry_round_trip(distro):
    msg = rt.make_odometry(1.5, -2.0, 2.5, 0.3, -0.1, stamp=1_700_000_000.25, vy=0.05, distro=distro)
    odom = rt.decode_value(rt.ODOMETRY, rt.encode(rt.ODOMETRY, msg, distro), distro)
    assert (odom.x, odom.y, odom.vx, odom.vy, odom.wz) == (1.5, -2.0, 0.3, 0.05, -0.1)
    assert odom.yaw == pytest.approx(2.5)
    assert odom.stamp == pytest.approx(1_700_000_000.25)
    assert (odom.frame_id, odom.child_frame_id) == ("odom", "base_link")


def test_pose_string_imu_and_camera_info_round_trips():
    pose = rt.decode_value(rt.POSE_STAMPED, rt.encode(rt.POSE_STAMPED, rt.make_pose_stamped(3, 4, -1.0, "odom", 12.5)))
    assert (pose.x, pose.y, pose.frame_id, pose.stamp) == (3, 4, "odom", 12.5)
    assert pose.yaw == pytest.approx(-1.0)
    assert rt.decode_value(rt.STRING, rt.encode(rt.STRING, rt.make_string("mode=follow lock=1"))) == (
        "mode=follow lock=1")
    imu = rt.decode_value(rt.IMU, rt.encode(rt.IMU, rt.make_imu((0.0, 0.0, 0.2), (0.1, 0.0, 9.81), 5.0, yaw=0.7)))
    assert imu.angular_velocity == (0.0, 0.0, 0.2) and imu.linear_acceleration == (0.1, 0.0, 9.81)
    assert imu.yaw == pytest.approx(0.7)
    blind = rt.decode_value(rt.IMU, rt.encode(rt.IMU, rt.make_imu((0, 0, 0), (0, 0, 9.8), 5.0)))
    assert blind.orientation is None and blind.yaw is None
    K = np.array([[500.0, 0, 320], [0, 505.0, 240], [0, 0, 1]])
    info_msg = rt.make_camera_info(640, 480, K, (0.1, -0.2, 0, 0, 0.01))
    info = rt.decode_value(rt.CAMERA_INFO, rt.encode(rt.CAMERA_INFO, info_msg))
    assert (info.width, info.height, info.distortion_model) == (640, 480, "plumb_bob")
    np.testing.assert_array_equal(info.K, K)
    np.testing.assert_array_equal(info.D, [0.1, -0.2, 0, 0, 0.01])


def _wire_image(array, encoding, step=None):
    msg = rt.make_image(array, encoding, 3.5, step=step)
    return rt.decode_value(rt.IMAGE, rt.encode(rt.IMAGE, msg))


def test_images_decode_to_bgr_grey_and_16_bit():
    rng = np.random.default_rng(1)
    bgr = rng.integers(0, 256, (6, 8, 3), dtype=np.uint8)
    frame = _wire_image(bgr, "bgr8", step=30)  # padded rows
    assert frame.image.dtype == np.uint8 and frame.stamp == 3.5 and frame.encoding == "bgr8"
    np.testing.assert_array_equal(frame.image, bgr)
    np.testing.assert_array_equal(_wire_image(bgr[:, :, ::-1], "rgb8").image, bgr)
    alpha = np.full((6, 8, 1), 255, np.uint8)
    np.testing.assert_array_equal(_wire_image(np.concatenate([bgr, alpha], 2), "bgra8").image, bgr)
    np.testing.assert_array_equal(_wire_image(np.concatenate([bgr[:, :, ::-1], alpha], 2), "rgba8").image, bgr)
    grey = bgr[:, :, 0]
    assert _wire_image(grey, "mono8").image.shape == (6, 8)
    np.testing.assert_array_equal(_wire_image(grey, "mono8").image, grey)
    depth = rng.integers(0, 65536, (6, 8), dtype=np.uint16)
    for enc in ("mono16", "16UC1"):
        out = _wire_image(depth, enc).image
        assert out.dtype == np.uint16
        np.testing.assert_array_equal(out, depth)


def test_big_endian_16_bit_images():
    depth = np.arange(48, dtype=np.uint16).reshape(6, 8) * 1000
    msg = rt.make_image(depth, "16UC1", 0.0)
    msg.data = depth.astype(">u2").view(np.uint8).reshape(-1)
    msg.is_bigendian = 1
    np.testing.assert_array_equal(rt.decode_value(rt.IMAGE, rt.encode(rt.IMAGE, msg)).image, depth)


def test_yuv422_images():
    grey = np.full((4, 6), 128, np.uint8)
    uyvy = np.stack([np.full((4, 6), 128, np.uint8), grey], axis=2)  # U/V = 128: no colour
    for enc, planes in (("yuv422", uyvy), ("yuyv", uyvy[:, :, ::-1])):
        img = _wire_image(planes, enc).image
        assert img.shape == (4, 6, 3)
        assert np.abs(img.astype(int) - 128).max() <= 2


def test_compressed_images():
    rng = np.random.default_rng(2)
    bgr = cv2_smooth(rng.integers(0, 256, (32, 48, 3), dtype=np.uint8))
    jpeg = rt.decode_value(rt.COMPRESSED_IMAGE, rt.encode(rt.COMPRESSED_IMAGE, rt.make_compressed_image(bgr, 1.0)))
    assert jpeg.image.shape == bgr.shape and np.abs(jpeg.image.astype(int) - bgr).mean() < 8
    depth = rng.integers(0, 65536, (16, 16), dtype=np.uint16)
    png = rt.decode_value(rt.COMPRESSED_IMAGE,
                          rt.encode(rt.COMPRESSED_IMAGE, rt.make_compressed_image(depth, 1.0, fmt="png")))
    np.testing.assert_array_equal(png.image, depth)
    msg = rt.make_compressed_image(depth, 1.0, fmt="png")
    msg.format = "16UC1; compressedDepth png"
    msg.data = np.concatenate([np.zeros(12, np.uint8), msg.data])
    np.testing.assert_array_equal(rt.decode_value(rt.COMPRESSED_IMAGE, rt.encode(rt.COMPRESSED_IMAGE, msg)).image,
                                  depth)


def cv2_smooth(img):
    import cv2

    return cv2.GaussianBlur(img, (7, 7), 3)


# -- malformed input: one DecodeError, with a reason, and no deep traceback


def _decode_error(msg_type, data):
    with pytest.raises(rt.DecodeError) as info:
        rt.decode_value(msg_type, data)
    assert info.value.__cause__ is None
    assert info.value.__context__ is None or info.value.__suppress_context__
    return info.value


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00", b"garbage!", b"\x00\x07\x00\x00" + bytes(48),
                                  b"\x00\x01\x00\x00" + bytes(20)])
def test_undecodable_bytes(data):
    assert _decode_error(rt.TWIST, data).reason == "undecodable"


def test_truncated_and_corrupt_messages():
    odom = rt.encode(rt.ODOMETRY, rt.make_odometry(1, 2, 0.3, 0.1, 0.0, 5.0))
    assert _decode_error(rt.ODOMETRY, odom[:-40]).reason == "undecodable"
    bad_string = b"\x00\x01\x00\x00" + struct.pack("<I", 3) + b"\xff\xfe\x00"
    assert _decode_error(rt.STRING, bad_string).reason == "undecodable"
    huge_string = b"\x00\x01\x00\x00" + struct.pack("<I", 2**31 - 1)
    assert _decode_error(rt.STRING, huge_string).reason == "undecodable"


def _raw(msg_type, msg):
    """CDR straight from rosbags, past encode()'s finiteness check (what a broken driver sends)."""
    return bytes(rt.typestore("jazzy").serialize_cdr(msg, msg_type))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_odometry_is_malformed(bad):
    msg = rt.make_odometry(1, 2, 0.3, 0.1, 0.0, 5.0)
    msg.twist.twist.linear.x = bad
    err = _decode_error(rt.ODOMETRY, _raw(rt.ODOMETRY, msg))
    assert err.reason == "non_finite" and "twist.twist.linear.x" in str(err)
    cov = rt.make_odometry(1, 2, 0.3, 0.1, 0.0, 5.0)
    cov.pose.covariance[7] = bad
    assert _decode_error(rt.ODOMETRY, _raw(rt.ODOMETRY, cov)).reason == "non_finite"
    imu = rt.make_imu((0, 0, bad), (0, 0, 9.8), 1.0)
    assert _decode_error(rt.IMU, _raw(rt.IMU, imu)).reason == "non_finite"
    with pytest.raises(rt.EncodeError, match="not finite"):
        rt.encode(rt.TWIST, rt.make_twist(bad, 0.0))


def test_senseless_messages_are_invalid():
    zero_quat = rt.make_odometry(1, 2, 0.0, 0.0, 0.0, 5.0)
    zero_quat.pose.pose.orientation.w = 0.0
    assert _decode_error(rt.ODOMETRY, rt.encode(rt.ODOMETRY, zero_quat)).reason == "invalid"
    short = rt.make_image(np.zeros((4, 4, 3), np.uint8), "bgr8", 0.0)
    short.height = 5
    assert _decode_error(rt.IMAGE, rt.encode(rt.IMAGE, short)).reason == "invalid"
    odd = rt.make_image(np.zeros((4, 4, 3), np.uint8), "bgr8", 0.0)
    odd.encoding = "bayer_rggb8"
    assert "unsupported image encoding" in str(_decode_error(rt.IMAGE, rt.encode(rt.IMAGE, odd)))
    junk = rt.make_compressed_image(np.zeros((8, 8, 3), np.uint8), 0.0)
    junk.data = np.frombuffer(b"not a jpeg at all", np.uint8).copy()
    assert _decode_error(rt.COMPRESSED_IMAGE, rt.encode(rt.COMPRESSED_IMAGE, junk)).reason == "invalid"


def test_encode_refuses_the_wrong_message():
    with pytest.raises(rt.EncodeError, match="expected a geometry_msgs/msg/Twist"):
        rt.encode(rt.TWIST, rt.make_string("x"))
    with pytest.raises(rt.EncodeError, match="bgr8"):
        rt.make_image(np.zeros((4, 4), np.uint8), "bgr8", 0.0)
