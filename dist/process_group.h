#ifndef FLOWCLAS_DIST_PROCESS_GROUP_H_
#define FLOWCLAS_DIST_PROCESS_GROUP_H_

// ProcessGroup: the processes of one data-parallel run, and the few collectives training and
// evaluation need, on MPI.
//
//   mpirun -np 2 ./build/apps/flowclas_train ...     (or srun under Slurm)
//   const dist::ProcessGroup& world = dist::ProcessGroup::World();
//   world.rank(), world.size()                        0..N-1, N
//   world.AllreduceSum(grads.data(), grads.size());   in place, every rank gets the same sum
//   world.Broadcast(&run_dir);                        rank 0's value on every rank
//
// World() initialises MPI on its first call, and only when the environment says a launcher
// started this process (Open MPI's mpirun: OMPI_COMM_WORLD_SIZE; PMIx, e.g. srun --mpi=pmix:
// PMIX_RANK; PMI/PMI2, e.g. MPICH or srun --mpi=pmi2: PMI_SIZE). Otherwise — and always when the
// project was built without MPI (process_group_single.cc) — it is a group of one whose
// collectives copy nothing and return at once: a single-process run does no communication and
// needs no launcher. MPI is finalised at exit.
//
// Failure: a collective blocks until every rank has entered it, so a rank that stops without
// telling the others would hang them. RunOrAbort() catches the exception that ends a rank,
// prints "<name>: error (rank r of N): <what>" and calls MPI_Abort, which makes the launcher kill
// every rank (non-zero exit, within a second or two). In a group of one it rethrows instead, so
// the binaries report the error themselves, as one line and exit code 1 (apps/app_main.h).
//
// Threads: MPI is initialised with MPI_THREAD_FUNNELED; call the collectives from the thread that
// called World() (the training loop's), never from loader or pool threads.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace flowclas::dist {

class ProcessGroup {
 public:
  // The group of every process the launcher started (a group of one without a launcher).
  static const ProcessGroup& World();
  // Whether this build can run on several processes (MPI was found when it was configured).
  static bool BuiltWithMpi();

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }

  // Element-wise sums / extrema over the ranks, in place; every rank receives the same bits.
  void AllreduceSum(float* data, int64_t n) const;
  void AllreduceSum(double* data, int64_t n) const;
  void AllreduceMin(double* data, int64_t n) const;
  void AllreduceMax(double* data, int64_t n) const;

  // A sum that runs while the caller does other work; Wait() before reading `data`.
  //
  // The started sums run on a communicator of their own (a duplicate of the world's), so a rank
  // may start one before or after a blocking collective that another rank starts it after or
  // before: only the started sums' order among themselves must be the same on every rank (a
  // mismatch there sums the wrong buffers together, or hangs). Open MPI has no progress thread by
  // default: a started sum advances only inside MPI calls, so call Test() now and then while
  // working (train/gradient_reducer.h does, between the entries of the backward).
  class Pending {
   public:
    Pending() = default;
    Pending(Pending&& other) noexcept;
    Pending& operator=(Pending&& other) noexcept;
    ~Pending();  // waits
    void Wait();
    // Advances the sum (and every other one started) without blocking; true once it is done
    // (then `data` holds the sum and Wait() returns at once).
    bool Test();

   private:
    friend class ProcessGroup;
    void* request_ = nullptr;  // an MPI_Request, owned
  };
  Pending StartAllreduceSum(float* data, int64_t n) const;

  // Rank `root`'s bytes / string on every rank.
  void Broadcast(void* data, int64_t bytes, int root = 0) const;
  void Broadcast(std::string* s, int root = 0) const;

  // Each rank's `n` floats, concatenated in rank order, on every rank (`all` holds size() x n).
  void Allgather(const float* mine, int64_t n, float* all) const;
  // Each rank's bytes on rank 0, in rank order (the other ranks get an empty list).
  std::vector<std::string> GatherToRoot(const std::string& mine) const;

  void Barrier() const;
  // Ends every rank of the group with `code` (the launcher kills the others). Never returns.
  [[noreturn]] void Abort(int code) const;

  // Runs `body`; an exception leaving it ends every rank (see the top of this file).
  int RunOrAbort(const std::string& name, const std::function<int()>& body) const;

 private:
  ProcessGroup(int rank, int size) : rank_(rank), size_(size) {}
  int rank_ = 0;
  int size_ = 1;
};

// Whether the environment says a launcher (mpirun, srun) started this process.
bool LaunchedByMpi();

}  // namespace flowclas::dist

#endif  // FLOWCLAS_DIST_PROCESS_GROUP_H_
