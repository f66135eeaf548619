// The launch every build has: one process, and the MPI launchers' environment read.

#include "launch.h"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <string>
#include <thread>

namespace keylight::cli {

int launcherProcessCount() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
    if (const char* value = std::getenv(name)) {
      const int n = std::atoi(value);
      if (n > 0) return n;
    }
  }
  return 0;
}

int threadsPerLocalRank(int local_ranks) {
  const int machine = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  cpu_set_t mask;
  CPU_ZERO(&mask);
  const int allowed = sched_getaffinity(0, sizeof mask, &mask) == 0 ? CPU_COUNT(&mask) : machine;
  if (allowed < machine) return std::max(1, allowed);
  return std::max(1, machine / std::max(1, local_ranks));
}

int launcherRank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"})
    if (const char* value = std::getenv(name)) return std::max(0, std::atoi(value));
  return 0;
}

namespace {

class OneProcess final : public Launch {
 public:
  WorkGroup& group() override { return group_; }
  int localSize() const override { return 1; }
  [[noreturn]] void abortJob(int status) override { std::exit(status); }

 private:
  SingleProcess group_;
};

}  // namespace

std::unique_ptr<Launch> oneProcessLaunch() { return std::make_unique<OneProcess>(); }

}  // namespace keylight::cli
