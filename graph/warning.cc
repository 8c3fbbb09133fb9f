#include "graph/warning.h"

#include <iostream>
#include <mutex>
#include <utility>

namespace flowclas {

namespace {

struct SinkState {
  std::mutex mutex;
  WarningSink sink;
};

SinkState& State() {
  static SinkState state;
  return state;
}

}  // namespace

void SetWarningSink(WarningSink sink) {
  SinkState& s = State();
  const std::lock_guard<std::mutex> lock(s.mutex);
  s.sink = std::move(sink);
}

void Warn(const std::string& line) {
  SinkState& s = State();
  const std::lock_guard<std::mutex> lock(s.mutex);
  if (s.sink) {
    s.sink(line);
  } else {
    std::cerr << "WARNING: " << line << std::endl;
  }
}

}  // namespace flowclas
