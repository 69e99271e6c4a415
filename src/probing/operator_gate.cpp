#include "leaf_probe/probing/operator_gate.h"

#include <chrono>

namespace leaf_probe {

void OperatorGate::ask(const std::string& what) {
  std::lock_guard<std::mutex> lock(mutex_);
  question_ = what;
  answer_.reset();
}

OperatorGate::Answer OperatorGate::wait(double timeout_s, const std::function<bool()>& stopped, double poll_s) {
  using Clock = std::chrono::steady_clock;
  const auto started = Clock::now();
  const auto poll = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(poll_s));
  std::unique_lock<std::mutex> lock(mutex_);
  if (!question_) return Answer::kStopped;
  for (;;) {
    if (answer_) break;
    if (stopped && stopped()) {
      answer_ = Answer::kStopped;
      break;
    }
    if (timeout_s > 0.0 && std::chrono::duration<double>(Clock::now() - started).count() >= timeout_s) {
      answer_ = Answer::kTimeout;
      break;
    }
    cv_.wait_for(lock, poll);
  }
  const Answer answer = *answer_;
  question_.reset();
  answer_.reset();
  return answer;
}

bool OperatorGate::reply(bool proceed, std::string& message) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!question_) {
      message = "nothing waits for the operator";
      return false;
    }
    if (answer_) {
      message = *question_ + " was answered already";
      return false;
    }
    answer_ = proceed ? Answer::kContinue : Answer::kSkip;
    message = (proceed ? "continuing with " : "skipping ") + *question_;
  }
  cv_.notify_all();
  return true;
}

std::optional<std::string> OperatorGate::asking() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (answer_) return std::nullopt;
  return question_;
}

const char* toString(OperatorGate::Answer answer) {
  switch (answer) {
    case OperatorGate::Answer::kContinue:
      return "continue";
    case OperatorGate::Answer::kSkip:
      return "skip";
    case OperatorGate::Answer::kTimeout:
      return "timeout";
    case OperatorGate::Answer::kStopped:
      return "stopped";
  }
  return "?";
}

}  // namespace leaf_probe
