// What ProcessGroup does the same way with and without MPI.
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "dist/process_group.h"

namespace flowclas::dist {

bool LaunchedByMpi() {
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"})
    if (std::getenv(var)) return true;
  return false;
}

int ProcessGroup::RunOrAbort(const std::string& name, const std::function<int()>& body) const {
  if (size_ == 1) return body();
  try {
    return body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error (rank %d of %d): %s\n", name.c_str(), rank_, size_, e.what());
    std::fflush(stderr);
    Abort(1);
  }
}

ProcessGroup::Pending::Pending(Pending&& other) noexcept : request_(other.request_) {
  other.request_ = nullptr;
}

ProcessGroup::Pending& ProcessGroup::Pending::operator=(Pending&& other) noexcept {
  if (this != &other) {
    Wait();
    request_ = other.request_;
    other.request_ = nullptr;
  }
  return *this;
}

ProcessGroup::Pending::~Pending() { Wait(); }

}  // namespace flowclas::dist
