#pragma once
// The processes one `keylight animate` runs as (docs/animation.md, "Distributed runs"):
// this process alone, or the ranks of an MPI job when keylight was built with MPI and an
// MPI launcher (mpirun, mpiexec, srun) started it. The animation's stages see only the
// WorkGroup; the rest is what the command itself needs around them.

#include <keylight/planner/work_group.h>

#include <memory>
#include <stdexcept>
#include <string>

namespace keylight::cli {

class Launch {
 public:
  virtual ~Launch() = default;
  virtual WorkGroup& group() = 0;
  // The processes of the group on this machine (to share its cores between them).
  virtual int localSize() const = 0;
  // Ends every process of the job with this status: for a failure on one process while
  // the others would wait for it.
  [[noreturn]] virtual void abortJob(int status) = 0;
};

// The number of processes an MPI launcher started, read from its environment (Open MPI,
// MPICH and Slurm's PMI), 0 when none started this one.
int launcherProcessCount();
// This process's rank as the launcher's environment gives it, 0 when none does.
int launcherRank();

// Worker threads for each of local_ranks ranks on this machine: the cores this process
// may use when the launcher bound it to fewer than the machine has (each rank then has
// its own), else the machine's cores shared among the ranks; at least 1.
int threadsPerLocalRank(int local_ranks);

// Joins the group the launcher started: MPI's when launcherProcessCount() says so (or a
// PMIx launcher that does not say how many), else this process alone. Throws
// std::runtime_error when an MPI launcher started several processes of a keylight built
// without MPI (each would run the whole animation).
std::unique_ptr<Launch> joinLaunch(int& argc, char**& argv);

// A problem setting up the job that the group has agreed on: printed (when print) by
// main without aborting, since every process stops at the same point.
struct JobSetupError : std::runtime_error {
  JobSetupError(const std::string& message, bool print_it) : std::runtime_error(message), print(print_it) {}
  bool print;
};

}  // namespace keylight::cli
