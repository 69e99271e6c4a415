#include "leaf_probe/fake_ur/fake_ur_protocol.h"

#include <gtest/gtest.h>

namespace leaf_probe {
namespace {

TEST(FakeUrProtocolTest, RealtimePacketLayout) {
  FakeUrArmState s;
  s.time_s = 12.5;
  s.q_actual << 0.1, -0.2, 0.3, -0.4, 0.5, -0.6;
  s.q_target << 1, 2, 3, 4, 5, 6;
  s.qd_actual << 0.01, 0.02, 0.03, 0.04, 0.05, 0.06;
  s.safety_mode = UrSafetyMode::kProtectiveStop;
  UrStateExtras e;
  e.tcp_pose << 0.5, 0.1, 0.2, 0.0, 3.14, 0.0;
  const auto packet = encodeRealtimePacket(s, e);
  ASSERT_EQ(packet.size(), ur_realtime::kPacketSize);
  // 4-byte big-endian message size first.
  EXPECT_EQ((packet[0] << 24) | (packet[1] << 16) | (packet[2] << 8) | packet[3], 1108);
  EXPECT_DOUBLE_EQ(readBigEndianDouble(packet.data() + 4), 12.5);
  for (int i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(readBigEndianDouble(packet.data() + 252 + 8 * i), s.q_actual[i]);
    EXPECT_DOUBLE_EQ(readBigEndianDouble(packet.data() + 12 + 8 * i), s.q_target[i]);
    EXPECT_DOUBLE_EQ(readBigEndianDouble(packet.data() + 300 + 8 * i), s.qd_actual[i]);
    EXPECT_DOUBLE_EQ(readBigEndianDouble(packet.data() + 444 + 8 * i), e.tcp_pose[i]);
  }
  EXPECT_DOUBLE_EQ(readBigEndianDouble(packet.data() + 756), 7.0);  // RUNNING
  EXPECT_DOUBLE_EQ(readBigEndianDouble(packet.data() + 812), 3.0);  // PROTECTIVE_STOP
}

TEST(FakeUrProtocolTest, RtdeVariableTypes) {
  EXPECT_EQ(*rtdeOutputType("timestamp"), RtdeType::kDouble);
  EXPECT_EQ(*rtdeOutputType("actual_q"), RtdeType::kVector6d);
  EXPECT_EQ(*rtdeOutputType("actual_TCP_pose"), RtdeType::kVector6d);
  EXPECT_EQ(*rtdeOutputType("robot_mode"), RtdeType::kInt32);
  EXPECT_EQ(*rtdeOutputType("safety_mode"), RtdeType::kInt32);
  EXPECT_EQ(*rtdeOutputType("joint_mode"), RtdeType::kVector6Int32);
  EXPECT_EQ(*rtdeOutputType("output_int_register_12"), RtdeType::kInt32);
  EXPECT_FALSE(rtdeOutputType("output_int_register_48").has_value());
  EXPECT_FALSE(rtdeOutputType("actual_banana").has_value());
  EXPECT_EQ(*rtdeInputType("input_double_register_3"), RtdeType::kDouble);
  EXPECT_FALSE(rtdeInputType("actual_q").has_value());
}

TEST(FakeUrProtocolTest, RtdeValuesAreBigEndian) {
  FakeUrArmState s;
  s.q_actual << 1, 2, 3, 4, 5, 6;
  std::vector<uint8_t> out;
  appendRtdeValue("actual_q", RtdeType::kVector6d, s, {}, out);
  ASSERT_EQ(out.size(), 48u);
  EXPECT_DOUBLE_EQ(readBigEndianDouble(out.data() + 40), 6.0);
  out.clear();
  appendRtdeValue("robot_mode", RtdeType::kInt32, s, {}, out);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[3], 7);
  const auto package = rtdePackage(rtde::kControlPackageStart, {1});
  ASSERT_EQ(package.size(), 4u);
  EXPECT_EQ(package[0], 0);
  EXPECT_EQ(package[1], 4);
  EXPECT_EQ(package[2], 'S');
}

}  // namespace
}  // namespace leaf_probe
