// The operator's turn between the accuracy test's orientations (probing/operator_gate.h): answers from another
// thread, an answer before the wait, skip, timeout, stop, and answers nobody asked for.
#include "leaf_probe/probing/operator_gate.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace leaf_probe {
namespace {

TEST(OperatorGate, ContinueAndSkipFromAnotherThread) {
  OperatorGate gate;
  for (bool proceed : {true, false}) {
    gate.ask("y+30");
    ASSERT_EQ(gate.asking().value_or(""), "y+30");
    std::thread operator_thread([&] {
      // Answers once the question is visible; the wait below blocks until then.
      while (!gate.asking()) std::this_thread::yield();
      std::string message;
      EXPECT_TRUE(gate.reply(proceed, message));
      EXPECT_NE(message.find("y+30"), std::string::npos) << message;
    });
    const auto answer = gate.wait(
        0.0, [] { return false; }, 0.01);
    operator_thread.join();
    EXPECT_EQ(answer, proceed ? OperatorGate::Answer::kContinue : OperatorGate::Answer::kSkip);
    EXPECT_FALSE(gate.asking().has_value());
  }
}

TEST(OperatorGate, AnAnswerBeforeTheWaitCounts) {
  OperatorGate gate;
  gate.ask("x0");
  std::string message;
  ASSERT_TRUE(gate.reply(true, message));
  EXPECT_FALSE(gate.reply(false, message));  // answered already
  EXPECT_NE(message.find("answered already"), std::string::npos) << message;
  EXPECT_EQ(gate.wait(0.0, nullptr), OperatorGate::Answer::kContinue);
}

TEST(OperatorGate, NobodyAskedNothingToAnswer) {
  OperatorGate gate;
  std::string message;
  EXPECT_FALSE(gate.reply(true, message));
  EXPECT_EQ(message, "nothing waits for the operator");
  EXPECT_EQ(gate.wait(0.0, nullptr), OperatorGate::Answer::kStopped);
}

TEST(OperatorGate, TimeoutAndStop) {
  OperatorGate gate;
  gate.ask("x-60");
  EXPECT_EQ(gate.wait(
                0.05, [] { return false; }, 0.01),
            OperatorGate::Answer::kTimeout);
  std::string message;
  EXPECT_FALSE(gate.reply(true, message)) << "the question closed with the timeout";
  gate.ask("x+60");
  std::atomic<int> polls{0};
  // Stopped on the third poll (shutdown); no timeout set.
  EXPECT_EQ(gate.wait(
                0.0, [&] { return ++polls >= 3; }, 0.001),
            OperatorGate::Answer::kStopped);
  EXPECT_GE(polls.load(), 3);
}

}  // namespace
}  // namespace leaf_probe
