// The driver's decoders: real-time packets of every documented length (built here from the documented offsets),
// the fake controller's 1108-byte packets, RTDE packages, and fuzzed / truncated / garbage input (fixed seeds).
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "leaf_probe/driver/ur_protocol.h"
#include "leaf_probe/fake_ur/fake_ur_protocol.h"

namespace leaf_probe {
namespace {

using namespace ur;
namespace rt = ur::realtime;
namespace rd = ur::rtde;

void writeDouble(std::vector<uint8_t>& b, size_t offset, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int i = 0; i < 8; ++i) b[offset + i] = static_cast<uint8_t>(bits >> (56 - 8 * i));
}

void writeLength(std::vector<uint8_t>& b, uint32_t n) {
  for (int i = 0; i < 4; ++i) b[i] = static_cast<uint8_t>(n >> (24 - 8 * i));
}

/// A packet of `bytes` with joints q (q_actual at 252), time 12.5, and modes at the 3.x offsets.
std::vector<uint8_t> packet(size_t bytes, const JointVector& q, double robot_mode = 7, double safety_mode = 1,
                            double program_state = 2) {
  std::vector<uint8_t> b(bytes, 0);
  writeLength(b, static_cast<uint32_t>(bytes));
  writeDouble(b, 4, 12.5);
  for (int i = 0; i < 6; ++i) {
    writeDouble(b, 12 + 8 * i, q[i] + 0.5);  // q target
    writeDouble(b, 252 + 8 * i, q[i]);
    writeDouble(b, 300 + 8 * i, 0.01 * i);
  }
  if (bytes > 756) writeDouble(b, 756, robot_mode);
  if (bytes >= 1044) {
    writeDouble(b, 812, safety_mode);
    writeDouble(b, 940, 0.75);
  }
  if (bytes >= 1060) writeDouble(b, 1052, program_state);
  return b;
}

const JointVector kQ = (JointVector() << 0.1, -1.2, 1.3, -1.6, -1.57, 0.2).finished();

TEST(UrRealtime, DecodesEveryDocumentedLength) {
  for (size_t bytes : {756u, 764u, 812u, 1044u, 1060u, 1108u, 1116u, 1140u, 1220u}) {
    SCOPED_TRACE(bytes);
    const auto b = packet(bytes, kQ, bytes < 1044 ? 0 : 7);  // 1.x: 0 = running
    auto s = rt::decodePacket(b.data(), b.size());
    ASSERT_TRUE(s.ok()) << s.error();
    EXPECT_EQ(s->packet_size, bytes);
    EXPECT_DOUBLE_EQ(s->controller_time_s, 12.5);
    for (int i = 0; i < 6; ++i) {
      EXPECT_DOUBLE_EQ(s->q_actual[i], kQ[i]);
      EXPECT_DOUBLE_EQ(s->q_target[i], kQ[i] + 0.5);
      EXPECT_DOUBLE_EQ(s->qd_actual[i], 0.01 * i);
    }
    if (bytes == 756) {
      EXPECT_EQ(s->robot_mode, RobotMode::kUnknown);
    } else {
      EXPECT_EQ(s->robot_mode, RobotMode::kRunning);
    }
    EXPECT_EQ(s->program_running.has_value(), bytes >= 1060);
    if (bytes >= 1060) {
      EXPECT_TRUE(*s->program_running);
    }
    if (bytes >= 1044) {
      EXPECT_EQ(s->safety_mode, SafetyMode::kNormal);
      EXPECT_DOUBLE_EQ(s->speed_scaling, 0.75);
    }
  }
}

TEST(UrRealtime, ModesAndLegacyModes) {
  auto b = packet(1060, kQ, 7, 3, 1);
  auto s = rt::decodePacket(b.data(), b.size());
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->safety_mode, SafetyMode::kProtectiveStop);
  EXPECT_FALSE(*s->program_running);
  b = packet(1044, kQ, 3, 7);
  s = rt::decodePacket(b.data(), b.size());
  EXPECT_EQ(s->robot_mode, RobotMode::kPowerOff);
  EXPECT_TRUE(isEmergencyStop(s->safety_mode));
  b = packet(812, kQ, 4);  // 1.x security stopped
  s = rt::decodePacket(b.data(), b.size());
  EXPECT_EQ(s->safety_mode, SafetyMode::kProtectiveStop);
  b = packet(764, kQ, 7);  // 1.x no power
  s = rt::decodePacket(b.data(), b.size());
  EXPECT_EQ(s->robot_mode, RobotMode::kPowerOff);
  b = packet(1108, kQ, 42.5, 99);  // nonsense codes are unknown, not a crash
  s = rt::decodePacket(b.data(), b.size());
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->robot_mode, RobotMode::kUnknown);
  EXPECT_EQ(s->safety_mode, SafetyMode::kUnknown);
}

TEST(UrRealtime, ReadsTheFakeControllersPackets) {
  FakeUrArmState state;
  state.time_s = 3.25;
  state.q_actual = kQ;
  state.robot_mode = UrRobotMode::kRunning;
  state.safety_mode = UrSafetyMode::kProtectiveStop;
  UrStateExtras extras;
  extras.program_running = true;
  const auto b = encodeRealtimePacket(state, extras);
  auto s = rt::decodePacket(b.data(), b.size());
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->packet_size, 1108u);
  EXPECT_DOUBLE_EQ(s->controller_time_s, 3.25);
  EXPECT_TRUE(s->q_actual.isApprox(kQ, 0.0));
  EXPECT_EQ(s->safety_mode, SafetyMode::kProtectiveStop);
  EXPECT_TRUE(*s->program_running);
}

TEST(UrRealtime, RejectsImpossibleLengthsAndGarbageValues) {
  EXPECT_EQ(rt::layoutForLength(0), nullptr);
  EXPECT_EQ(rt::layoutForLength(755), nullptr);
  EXPECT_EQ(rt::layoutForLength(1000), nullptr);  // between layouts
  EXPECT_EQ(rt::layoutForLength(1221), nullptr);  // not 4 + 8 n
  EXPECT_EQ(rt::layoutForLength(100000), nullptr);
  ASSERT_NE(rt::layoutForLength(1260), nullptr);  // a newer version appending five doubles
  EXPECT_EQ(rt::layoutForLength(1260)->bytes, 1220u);
  auto b = packet(1108, kQ);
  EXPECT_FALSE(rt::decodePacket(b.data(), 1100).ok());  // header says 1108
  writeDouble(b, 252, std::nan(""));
  EXPECT_FALSE(rt::decodePacket(b.data(), b.size()).ok());
  b = packet(1108, kQ);
  writeDouble(b, 4, -1.0);
  EXPECT_FALSE(rt::decodePacket(b.data(), b.size()).ok());
  b = packet(1108, kQ);
  writeDouble(b, 260, 1e9);
  EXPECT_FALSE(rt::decodePacket(b.data(), b.size()).ok());
}

TEST(UrRealtime, FramerCutsStreamsAnywhere) {
  std::vector<uint8_t> stream;
  for (size_t bytes : {1108u, 1044u, 812u, 1220u}) {
    const auto b = packet(bytes, kQ, 7);
    stream.insert(stream.end(), b.begin(), b.end());
  }
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    rt::StreamFramer framer;
    std::vector<std::vector<uint8_t>> packets;
    size_t at = 0;
    while (at < stream.size()) {
      const size_t n = std::min<size_t>(stream.size() - at, 1 + rng() % 700);
      ASSERT_TRUE(framer.feed(stream.data() + at, n, packets).ok());
      at += n;
    }
    ASSERT_EQ(packets.size(), 4u);
    EXPECT_EQ(packets[1].size(), 1044u);
    EXPECT_EQ(framer.buffered(), 0u);
  }
}

TEST(UrRealtime, FuzzedStreamsNeverCrashAndAreRejected) {
  std::mt19937 rng(1234);
  size_t rejected_streams = 0, decoded = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> bytes;
    const int kind = trial % 4;
    if (kind == 0) {  // pure garbage
      bytes.resize(rng() % 3000);
      for (auto& x : bytes) x = static_cast<uint8_t>(rng());
    } else if (kind == 1) {  // a valid packet cut short, then another
      auto b = packet(1108, kQ);
      bytes.assign(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(rng() % b.size()));
      bytes.insert(bytes.end(), b.begin(), b.end());
    } else if (kind == 2) {  // random length header over a valid body
      auto b = packet(1108, kQ);
      writeLength(b, static_cast<uint32_t>(rng()));
      bytes.swap(b);
    } else {  // valid header and length, random body
      auto b = packet(1060, kQ);
      for (size_t i = 4; i < b.size(); ++i) b[i] = static_cast<uint8_t>(rng());
      bytes.swap(b);
    }
    rt::StreamFramer framer;
    std::vector<std::vector<uint8_t>> packets;
    const Status s = framer.feed(bytes.data(), bytes.size(), packets);
    if (!s) ++rejected_streams;
    for (const auto& p : packets) {
      auto state = rt::decodePacket(p.data(), p.size());
      if (state) {
        ++decoded;
        EXPECT_TRUE(state->q_actual.allFinite());
      }
    }
  }
  EXPECT_GT(rejected_streams, 500u);  // most garbage has an impossible length
  EXPECT_LT(decoded, 2000u);
}

// ---------------------------------------------------------------------------------------------------------------
TEST(UrRtde, RequestsAreWellFormed) {
  const auto v = rd::requestProtocolVersion(2);
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v[0], 0);
  EXPECT_EQ(v[1], 5);
  EXPECT_EQ(v[2], 'V');
  EXPECT_EQ(v[4], 2);
  const auto o = rd::setupOutputs(125.0, {"timestamp", "actual_q"});
  EXPECT_EQ(o[2], 'O');
  EXPECT_EQ((o[0] << 8) | o[1], static_cast<int>(o.size()));
  EXPECT_EQ(std::string(o.begin() + 11, o.end()), "timestamp,actual_q");
}

rd::Package dataPackage(uint8_t id, const JointVector& q, int32_t safety, uint32_t runtime) {
  std::vector<uint8_t> p;
  p.push_back(id);
  putDouble(p, 7.0);
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 6; ++i) putDouble(p, q[i] + k);
  }
  putU32(p, 7);
  putU32(p, static_cast<uint32_t>(safety));
  putU32(p, runtime);
  putDouble(p, 1.0);
  return rd::Package{rd::kDataPackage, p};
}

rd::Package setupReply(const std::string& types) {
  std::string bytes = std::string(1, '\x01') + types;
  return rd::Package{rd::kSetupOutputs, std::vector<uint8_t>(bytes.begin(), bytes.end())};
}

TEST(UrRtde, SetupReplyAndDataPackage) {
  std::string types = "DOUBLE,VECTOR6D,VECTOR6D,VECTOR6D,INT32,INT32,UINT32,DOUBLE";
  rd::Package reply = setupReply(types);
  auto recipe = rd::parseSetupOutputsReply(reply, rd::outputVariables());
  ASSERT_TRUE(recipe.ok()) << recipe.error();
  auto s = rd::decodeDataPackage(dataPackage(1, kQ, 3, 2), *recipe);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_DOUBLE_EQ(s->controller_time_s, 7.0);
  EXPECT_TRUE(s->q_actual.isApprox(kQ, 0.0));
  EXPECT_DOUBLE_EQ(s->qd_actual[0], kQ[0] + 1);
  EXPECT_DOUBLE_EQ(s->q_target[0], kQ[0] + 2);
  EXPECT_EQ(s->safety_mode, SafetyMode::kProtectiveStop);
  EXPECT_TRUE(*s->program_running);
  EXPECT_FALSE(rd::decodeDataPackage(dataPackage(2, kQ, 1, 1), *recipe).ok());  // other recipe
  auto truncated = dataPackage(1, kQ, 1, 1);
  truncated.payload.pop_back();
  EXPECT_FALSE(rd::decodeDataPackage(truncated, *recipe).ok());

  types = "DOUBLE,NOT_FOUND,VECTOR6D,VECTOR6D,INT32,INT32,UINT32,DOUBLE";
  reply = setupReply(types);
  EXPECT_FALSE(rd::parseSetupOutputsReply(reply, rd::outputVariables()).ok());
}

TEST(UrRtde, FramerRejectsUndersizedAndSurvivesGarbage) {
  rd::StreamFramer framer;
  std::vector<rd::Package> packages;
  const uint8_t bad[] = {0, 1, 'U'};
  EXPECT_FALSE(framer.feed(bad, sizeof(bad), packages).ok());
  std::mt19937 rng(99);
  for (int trial = 0; trial < 500; ++trial) {
    rd::StreamFramer f;
    std::vector<uint8_t> bytes(rng() % 2000);
    for (auto& x : bytes) x = static_cast<uint8_t>(rng());
    packages.clear();
    (void)f.feed(bytes.data(), bytes.size(), packages);
    rd::Recipe recipe{1, {"DOUBLE", "VECTOR6D", "VECTOR6D", "VECTOR6D", "INT32", "INT32", "UINT32", "DOUBLE"}};
    for (const auto& p : packages) (void)rd::decodeDataPackage(p, recipe);
  }
}

}  // namespace
}  // namespace leaf_probe
