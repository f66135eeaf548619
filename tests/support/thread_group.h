#pragma once
// A WorkGroup of threads in one process, for tests: each thread is one "rank" with its
// own WorkGroup, as each MPI rank is, and the items of a shared stage are handed out
// dynamically from one counter. It holds the animation's stages to the WorkGroup contract
// without MPI (the MPI group itself is tested through mpirun).

#include <keylight/planner/work_group.h>

#include <atomic>
#include <barrier>
#include <mutex>
#include <string>
#include <vector>

namespace keylight::test {

class ThreadGroupHub {
 public:
  explicit ThreadGroupHub(int size) : size_(size), barrier_(size) {}

  class Rank final : public WorkGroup {
   public:
    Rank(ThreadGroupHub& hub, int rank) : hub_(hub), rank_(rank) {}
    int rank() const override { return rank_; }
    int size() const override { return hub_.size_; }
    void share(int count, const std::function<bool(int)>& work,
               const std::function<void(int, int)>& progress) override {
      if (rank_ == 0) {
        hub_.next_ = 0;
        hub_.done_ = hub_.reused_ = 0;
        hub_.progress_ = progress;
      }
      hub_.barrier_.arrive_and_wait();
      for (int item; (item = hub_.next_++) < count;) {
        const bool reused = work(item);
        const std::lock_guard<std::mutex> lock(hub_.mutex_);
        ++hub_.done_;
        if (reused) ++hub_.reused_;
        if (hub_.progress_) hub_.progress_(hub_.done_, hub_.reused_);
      }
      hub_.barrier_.arrive_and_wait();
    }
    void broadcast(std::string& bytes) override {
      if (rank_ == 0) hub_.bytes_ = bytes;
      hub_.barrier_.arrive_and_wait();
      bytes = hub_.bytes_;
      hub_.barrier_.arrive_and_wait();
    }
    void sum(std::vector<double>& values) override {
      if (rank_ == 0) hub_.values_.assign(values.size(), 0.0);
      hub_.barrier_.arrive_and_wait();
      {
        const std::lock_guard<std::mutex> lock(hub_.mutex_);
        for (std::size_t i = 0; i < values.size(); ++i) hub_.values_[i] += values[i];
      }
      hub_.barrier_.arrive_and_wait();
      values = hub_.values_;
      hub_.barrier_.arrive_and_wait();
    }
    std::vector<double> gather(double value) override {
      if (rank_ == 0) hub_.values_.assign(hub_.size_, 0.0);
      hub_.barrier_.arrive_and_wait();
      hub_.values_[rank_] = value;
      hub_.barrier_.arrive_and_wait();
      std::vector<double> all = rank_ == 0 ? hub_.values_ : std::vector<double>{};
      hub_.barrier_.arrive_and_wait();
      return all;
    }

   private:
    ThreadGroupHub& hub_;
    int rank_;
  };

 private:
  int size_;
  std::barrier<> barrier_;
  std::mutex mutex_;
  std::atomic<int> next_{0};
  int done_ = 0, reused_ = 0;
  std::function<void(int, int)> progress_;
  std::string bytes_;
  std::vector<double> values_;
};

}  // namespace keylight::test
