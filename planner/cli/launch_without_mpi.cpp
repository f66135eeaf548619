// joinLaunch of a keylight built without MPI: always one process, and a refusal when an
// MPI launcher started several (each would plan and write the whole animation).

#include "launch.h"

#include <string>

namespace keylight::cli {

std::unique_ptr<Launch> oneProcessLaunch();

std::unique_ptr<Launch> joinLaunch(int&, char**&) {
  const int n = launcherProcessCount();
  if (n > 1)
    throw std::runtime_error("an MPI launcher started " + std::to_string(n) +
                             " processes, but this keylight was built without MPI (install libopenmpi-dev and "
                             "build again, or run one process)");
  return oneProcessLaunch();
}

}  // namespace keylight::cli
