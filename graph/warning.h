#ifndef FLOWCLAS_GRAPH_WARNING_H_
#define FLOWCLAS_GRAPH_WARNING_H_

// Warnings from library code that goes on after taking a fallback (an Actnorm channel constant in
// its initialisation batch gets the other channels' mean scale): one line each, to stderr by
// default. A program routes them elsewhere with SetWarningSink (a GUI's log, a test's capture);
// the scoring libraries thus need no logging library of their own.
//
//   Warn("Actnorm: channel 3 is constant in the initialisation batch; ...");
//   SetWarningSink([&](const std::string& line) { captured.push_back(line); });
//   SetWarningSink(nullptr);   // back to stderr
//
// Thread-safe: the sink is called under a lock, one line at a time.

#include <functional>
#include <string>

namespace flowclas {

using WarningSink = std::function<void(const std::string& line)>;

void SetWarningSink(WarningSink sink);  // nullptr: stderr ("WARNING: <line>")
void Warn(const std::string& line);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_WARNING_H_
