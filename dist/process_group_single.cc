// ProcessGroup when the project is built without MPI: always a group of one.
#include <algorithm>
#include <cstdlib>
#include <stdexcept>

#include "dist/process_group.h"

namespace flowclas::dist {

const ProcessGroup& ProcessGroup::World() {
  static const ProcessGroup* world = [] {
    if (LaunchedByMpi())
      throw std::runtime_error(
          "started by an MPI launcher, but this build has no MPI (install libopenmpi-dev and "
          "configure again); every rank would train alone");
    return new ProcessGroup(0, 1);
  }();
  return *world;
}

bool ProcessGroup::BuiltWithMpi() { return false; }

void ProcessGroup::AllreduceSum(float*, int64_t) const {}
void ProcessGroup::AllreduceSum(double*, int64_t) const {}
void ProcessGroup::AllreduceMin(double*, int64_t) const {}
void ProcessGroup::AllreduceMax(double*, int64_t) const {}
ProcessGroup::Pending ProcessGroup::StartAllreduceSum(float*, int64_t) const { return {}; }
void ProcessGroup::Pending::Wait() {}
bool ProcessGroup::Pending::Test() { return true; }
void ProcessGroup::Broadcast(void*, int64_t, int) const {}
void ProcessGroup::Broadcast(std::string*, int) const {}
void ProcessGroup::Allgather(const float* mine, int64_t n, float* all) const {
  std::copy(mine, mine + n, all);
}
std::vector<std::string> ProcessGroup::GatherToRoot(const std::string& mine) const { return {mine}; }
void ProcessGroup::Barrier() const {}
void ProcessGroup::Abort(int code) const { std::exit(code); }

}  // namespace flowclas::dist
