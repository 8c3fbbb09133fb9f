#include "graph/ops/onednn.h"

#include <pthread.h>

#include <initializer_list>

#ifdef FLOWCLAS_DNNL_PATH
#include <dlfcn.h>

#include <cstdlib>
#include <cstring>
#endif

namespace flowclas {

ScopedAsyncSignalsBlocked::ScopedAsyncSignalsBlocked() {
  sigset_t all;
  sigfillset(&all);
  for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP, SIGSYS}) sigdelset(&all, s);
  pthread_sigmask(SIG_BLOCK, &all, &saved_);
}

ScopedAsyncSignalsBlocked::~ScopedAsyncSignalsBlocked() {
  pthread_sigmask(SIG_SETMASK, &saved_, nullptr);
}

#ifdef FLOWCLAS_DNNL_PATH
namespace {

bool Load(OneDnn* dnnl) {
  const char* choice = std::getenv("FLOWCLAS_SGEMM");
  if (choice && std::strcmp(choice, "openblas") == 0) return false;
  void* lib = dlopen(FLOWCLAS_DNNL_PATH, RTLD_NOW | RTLD_LOCAL);
  if (!lib) return false;
#define FLOWCLAS_ONEDNN_LOOK_UP(name)                                     \
  dnnl->name = reinterpret_cast<decltype(dnnl->name)>(dlsym(lib, #name)); \
  if (!dnnl->name) return false;
  FLOWCLAS_ONEDNN_FUNCTIONS(FLOWCLAS_ONEDNN_LOOK_UP)
#undef FLOWCLAS_ONEDNN_LOOK_UP
  // dlsym on the handle also searches its dependencies: libgomp, oneDNN's thread runtime.
  dnnl->omp_set_num_threads = reinterpret_cast<void (*)(int)>(dlsym(lib, "omp_set_num_threads"));
  if (!dnnl->omp_set_num_threads) return false;
  return dnnl->dnnl_engine_create(&dnnl->engine, dnnl_cpu, 0) == dnnl_success;
}

}  // namespace

const OneDnn* LoadedOneDnn() {
  static const OneDnn* const loaded = [] {
    static OneDnn dnnl;
    return Load(&dnnl) ? &dnnl : nullptr;
  }();
  return loaded;
}

void SingleThreadedOneDnn(const OneDnn& dnnl) {
  thread_local const bool single_threaded = (dnnl.omp_set_num_threads(1), true);
  (void)single_threaded;
}
#endif  // FLOWCLAS_DNNL_PATH

}  // namespace flowclas
