// The operator's turn in a guided routine on the robot (the accuracy test's orientations): the routine asks
// (`ask`: what the operator should do) and waits (`wait`) until the operator answers from another thread (a ROS
// service: continue or skip), a timeout passes, or the routine is stopped. ROS-free; the node only forwards.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <string>

namespace leaf_probe {

class OperatorGate {
 public:
  enum class Answer { kContinue, kSkip, kTimeout, kStopped };

  /// A new question (replaces an unanswered one); `what` names the step ("x+30").
  void ask(const std::string& what);
  /// Blocks until the operator answers the open question, `timeout_s` passes (<= 0: no timeout) or `stopped()`
  /// returns true (polled every `poll_s`). The question is closed on return. Without an open question: kStopped.
  Answer wait(double timeout_s, const std::function<bool()>& stopped, double poll_s = 0.1);
  /// The operator's answer (proceed: continue, else skip). False with `message` saying why when no question is
  /// open (nothing waits for the operator) or it was answered already.
  bool reply(bool proceed, std::string& message);
  /// The open question's step, if any.
  std::optional<std::string> asking() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<std::string> question_;
  std::optional<Answer> answer_;
};

const char* toString(OperatorGate::Answer answer);

}  // namespace leaf_probe
