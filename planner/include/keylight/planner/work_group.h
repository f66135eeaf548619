#pragma once
// The processes that run one animation job together (docs/animation.md, "Distributed
// runs"): one process alone, or the ranks of an MPI job (the CLI's mpi_group.cpp). The
// animation's per-frame stages hand their items out through this interface, so the same
// stage code runs in one process, across MPI ranks, and in the batch stages of a job
// queue; it knows nothing of MPI, and the planner library never links MPI.

#include <functional>
#include <string>
#include <vector>

namespace keylight {

class WorkGroup {
 public:
  virtual ~WorkGroup() = default;
  // 0 is the process that solves the key-light path and writes the job's outputs.
  virtual int rank() const = 0;
  virtual int size() const = 0;

  // Runs work(item) for this process's share of items 0..count-1: every item runs on
  // exactly one process of the group, handed to whichever process asks next, so a
  // process that drew cheap frames takes more of them (frames differ in cost). work
  // returns true when it found the item already done (reused from the cache). On rank 0,
  // progress(done, reused) follows the whole group's items as they finish. Returns on
  // every process once every item is done, so what the items wrote is there to read.
  // An exception from work propagates on the process that threw it; a group of several
  // processes cannot go on without it (the MPI group aborts the job).
  virtual void share(int count, const std::function<bool(int item)>& work,
                     const std::function<void(int done, int reused)>& progress) = 0;
  // Rank 0's bytes, on every process.
  virtual void broadcast(std::string& bytes) = 0;
  // Element-wise sums over the group, on every process.
  virtual void sum(std::vector<double>& values) = 0;
  // Every process's value in rank order, on rank 0; empty on the others.
  virtual std::vector<double> gather(double value) = 0;
};

// The group of one process: items in order, on the calling thread.
class SingleProcess final : public WorkGroup {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void share(int count, const std::function<bool(int)>& work, const std::function<void(int, int)>& progress) override {
    int reused = 0;
    for (int item = 0; item < count; ++item) {
      if (work(item)) ++reused;
      if (progress) progress(item + 1, reused);
    }
  }
  void broadcast(std::string&) override {}
  void sum(std::vector<double>&) override {}
  std::vector<double> gather(double value) override { return {value}; }
};

}  // namespace keylight
