// ProcessGroup on MPI (built when CMake finds MPI; process_group_single.cc otherwise).
#include <mpi.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

#include "dist/process_group.h"

namespace flowclas::dist {

namespace {

// MPI counts are int: longer buffers go in pieces of 2^30 elements.
constexpr int64_t kMaxCount = int64_t(1) << 30;

void Check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(code, text, &len);
  throw std::runtime_error(std::string(what) + ": " + std::string(text, len));
}

template <typename S>
void Allreduce(S* data, int64_t n, MPI_Datatype type, MPI_Op op, MPI_Comm comm = MPI_COMM_WORLD) {
  for (int64_t at = 0; at < n; at += kMaxCount)
    Check(MPI_Allreduce(MPI_IN_PLACE, data + at, int(std::min(kMaxCount, n - at)), type, op, comm),
          "MPI_Allreduce");
}

// The communicator of the started sums (see Pending in the header).
MPI_Comm started_sums = MPI_COMM_NULL;

}  // namespace

const ProcessGroup& ProcessGroup::World() {
  static const ProcessGroup* world = [] {
    if (!LaunchedByMpi()) return new ProcessGroup(0, 1);
    int provided = 0;
    Check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    // Errors come back as codes (Check turns them into exceptions, RunOrAbort into an abort).
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    Check(MPI_Comm_dup(MPI_COMM_WORLD, &started_sums), "MPI_Comm_dup");
    std::atexit([] {
      int finalized = 0;
      MPI_Finalized(&finalized);
      if (!finalized) MPI_Finalize();
    });
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    return new ProcessGroup(rank, size);
  }();
  return *world;
}

bool ProcessGroup::BuiltWithMpi() { return true; }

void ProcessGroup::AllreduceSum(float* data, int64_t n) const {
  if (size_ > 1) Allreduce(data, n, MPI_FLOAT, MPI_SUM);
}
void ProcessGroup::AllreduceSum(double* data, int64_t n) const {
  if (size_ > 1) Allreduce(data, n, MPI_DOUBLE, MPI_SUM);
}
void ProcessGroup::AllreduceMin(double* data, int64_t n) const {
  if (size_ > 1) Allreduce(data, n, MPI_DOUBLE, MPI_MIN);
}
void ProcessGroup::AllreduceMax(double* data, int64_t n) const {
  if (size_ > 1) Allreduce(data, n, MPI_DOUBLE, MPI_MAX);
}

ProcessGroup::Pending ProcessGroup::StartAllreduceSum(float* data, int64_t n) const {
  Pending p;
  if (size_ == 1 || n == 0) return p;
  if (n > kMaxCount) {  // rare: done now, in pieces, among the started sums
    Allreduce(data, n, MPI_FLOAT, MPI_SUM, started_sums);
    return p;
  }
  auto* request = new MPI_Request;
  Check(MPI_Iallreduce(MPI_IN_PLACE, data, int(n), MPI_FLOAT, MPI_SUM, started_sums, request),
        "MPI_Iallreduce");
  p.request_ = request;
  return p;
}

void ProcessGroup::Pending::Wait() {
  if (!request_) return;
  auto* request = static_cast<MPI_Request*>(request_);
  request_ = nullptr;
  const int code = MPI_Wait(request, MPI_STATUS_IGNORE);
  delete request;
  Check(code, "MPI_Wait");
}

bool ProcessGroup::Pending::Test() {
  if (!request_) return true;
  auto* request = static_cast<MPI_Request*>(request_);
  int done = 0;
  Check(MPI_Test(request, &done, MPI_STATUS_IGNORE), "MPI_Test");
  if (!done) return false;
  request_ = nullptr;  // MPI_Test has freed the request
  delete request;
  return true;
}

void ProcessGroup::Broadcast(void* data, int64_t bytes, int root) const {
  if (size_ == 1) return;
  auto* p = static_cast<char*>(data);
  for (int64_t at = 0; at < bytes; at += kMaxCount)
    Check(MPI_Bcast(p + at, int(std::min(kMaxCount, bytes - at)), MPI_BYTE, root, MPI_COMM_WORLD),
          "MPI_Bcast");
}

void ProcessGroup::Broadcast(std::string* s, int root) const {
  if (size_ == 1) return;
  int64_t n = static_cast<int64_t>(s->size());
  Broadcast(&n, sizeof(n), root);
  s->resize(n);
  Broadcast(s->data(), n, root);
}

void ProcessGroup::Allgather(const float* mine, int64_t n, float* all) const {
  if (size_ == 1) {
    std::copy(mine, mine + n, all);
    return;
  }
  if (n > kMaxCount) throw std::invalid_argument("ProcessGroup::Allgather: more than 2^30 floats");
  Check(MPI_Allgather(mine, int(n), MPI_FLOAT, all, int(n), MPI_FLOAT, MPI_COMM_WORLD),
        "MPI_Allgather");
}

std::vector<std::string> ProcessGroup::GatherToRoot(const std::string& mine) const {
  if (size_ == 1) return {mine};
  const int64_t n = static_cast<int64_t>(mine.size());
  if (n > kMaxCount) throw std::invalid_argument("ProcessGroup::GatherToRoot: more than 1 GiB");
  std::vector<int> counts(size_), offsets(size_);
  const int count = int(n);
  Check(MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Gather");
  std::string all;
  if (is_root()) {
    int64_t total = 0;
    for (int r = 0; r < size_; ++r) {
      offsets[r] = int(total);
      total += counts[r];
    }
    if (total > kMaxCount) throw std::invalid_argument("ProcessGroup::GatherToRoot: more than 1 GiB");
    all.resize(total);
  }
  Check(MPI_Gatherv(mine.data(), count, MPI_BYTE, all.data(), counts.data(), offsets.data(),
                    MPI_BYTE, 0, MPI_COMM_WORLD),
        "MPI_Gatherv");
  std::vector<std::string> out;
  if (is_root())
    for (int r = 0; r < size_; ++r) out.push_back(all.substr(offsets[r], counts[r]));
  return out;
}

void ProcessGroup::Barrier() const {
  if (size_ > 1) Check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");
}

void ProcessGroup::Abort(int code) const {
  if (size_ > 1) MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

}  // namespace flowclas::dist
