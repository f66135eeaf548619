// joinLaunch with MPI: the ranks of the job as a WorkGroup. Rank 0 hands the items of
// each shared stage out one at a time from a dispatcher thread while it works on them
// too, so every rank, rank 0 included, works until the stage's items run out (dynamic
// assignment: frames differ in cost). Requests carry the asker's last item's outcome, so
// rank 0's progress counts the whole job's items.
//
// Every wait tests its request and sleeps between tests: MPI's blocking calls spin, and a
// rank spinning in a barrier takes a core from a rank still working on the same machine.

#include "launch.h"

#include <mpi.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace keylight::cli {

std::unique_ptr<Launch> oneProcessLaunch();

namespace {

constexpr int kRequestTag = 7101;  // rank -> 0: {finished an item, it was reused}
constexpr int kItemTag = 7102;     // 0 -> rank: the next item, or -1

// A short sleep that grows while nothing happens: a request answered within microseconds
// costs little, one that takes seconds costs no CPU.
class Backoff {
 public:
  void pause() {
    std::this_thread::sleep_for(wait_);
    wait_ = std::min(wait_ * 2, std::chrono::microseconds(2000));
  }
  void reset() { wait_ = std::chrono::microseconds(20); }

 private:
  std::chrono::microseconds wait_{20};
};

void waitGently(MPI_Request& request) {
  Backoff backoff;
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    backoff.pause();
  }
}

class MpiGroup final : public WorkGroup {
 public:
  MpiGroup() {
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }

  void share(int count, const std::function<bool(int)>& work, const std::function<void(int, int)>& progress) override {
    if (rank_ == 0)
      serve(count, work, progress);
    else
      ask(work);
    barrier();
  }
  void broadcast(std::string& bytes) override {
    std::uint64_t n = bytes.size();
    MPI_Request request;
    MPI_Ibcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD, &request);
    waitGently(request);
    bytes.resize(n);
    MPI_Ibcast(bytes.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD, &request);
    waitGently(request);
  }
  void sum(std::vector<double>& values) override {
    MPI_Request request;
    MPI_Iallreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD,
                   &request);
    waitGently(request);
  }
  std::vector<double> gather(double value) override {
    std::vector<double> all(rank_ == 0 ? size_ : 0);
    MPI_Request request;
    MPI_Igather(&value, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, 0, MPI_COMM_WORLD, &request);
    waitGently(request);
    return all;
  }
  void barrier() {
    MPI_Request request;
    MPI_Ibarrier(MPI_COMM_WORLD, &request);
    waitGently(request);
  }

 private:
  // A rank other than 0: asks for items until rank 0 says there are none left.
  void ask(const std::function<bool(int)>& work) const {
    int report[2] = {0, 0};
    for (;;) {
      MPI_Send(report, 2, MPI_INT, 0, kRequestTag, MPI_COMM_WORLD);
      int item = -1;
      MPI_Request request;
      MPI_Irecv(&item, 1, MPI_INT, 0, kItemTag, MPI_COMM_WORLD, &request);
      waitGently(request);
      if (item < 0) return;
      report[0] = 1;
      report[1] = work(item) ? 1 : 0;
    }
  }

  // Rank 0: items from one counter, to its own loop and, through the dispatcher thread,
  // to the others (the only thread calling MPI meanwhile: MPI_THREAD_SERIALIZED).
  void serve(int count, const std::function<bool(int)>& work, const std::function<void(int, int)>& progress) const {
    std::atomic<int> next{0};
    std::atomic<bool> stop{false};
    std::mutex progress_mutex;
    int done = 0, reused = 0;
    const auto finished = [&](bool was_reused) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      ++done;
      if (was_reused) ++reused;
      if (progress) progress(done, reused);
    };
    const auto dispatch = [&] {
      int open = size_ - 1;  // ranks not yet told that the items ran out
      int report[2];
      MPI_Request request;
      MPI_Status status;
      MPI_Irecv(report, 2, MPI_INT, MPI_ANY_SOURCE, kRequestTag, MPI_COMM_WORLD, &request);
      Backoff backoff;
      while (open > 0) {
        int arrived = 0;
        MPI_Test(&request, &arrived, &status);
        if (!arrived) {
          if (stop) {
            MPI_Cancel(&request);
            MPI_Request_free(&request);
            return;
          }
          backoff.pause();
          continue;
        }
        backoff.reset();
        if (report[0]) finished(report[1] != 0);
        int item = next.fetch_add(1);
        if (item >= count) {
          item = -1;
          --open;
        }
        MPI_Send(&item, 1, MPI_INT, status.MPI_SOURCE, kItemTag, MPI_COMM_WORLD);
        if (open > 0) MPI_Irecv(report, 2, MPI_INT, MPI_ANY_SOURCE, kRequestTag, MPI_COMM_WORLD, &request);
      }
    };
    std::thread dispatcher;
    if (size_ > 1) dispatcher = std::thread(dispatch);
    try {
      for (int item; (item = next.fetch_add(1)) < count;) finished(work(item));
    } catch (...) {
      stop = true;
      if (dispatcher.joinable()) dispatcher.join();
      throw;
    }
    if (dispatcher.joinable()) dispatcher.join();
  }

  int rank_ = 0, size_ = 1;
};

class MpiLaunch final : public Launch {
 public:
  MpiLaunch() {
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local);
    MPI_Comm_size(local, &local_size_);
    MPI_Comm_free(&local);
  }
  // Every rank leaves together, waiting without spinning while rank 0 writes the outputs.
  ~MpiLaunch() override {
    group_.barrier();
    MPI_Finalize();
  }
  WorkGroup& group() override { return group_; }
  int localSize() const override { return local_size_; }
  [[noreturn]] void abortJob(int status) override {
    MPI_Abort(MPI_COMM_WORLD, status);
    std::_Exit(status);
  }

 private:
  MpiGroup group_;
  int local_size_ = 1;
};

}  // namespace

std::unique_ptr<Launch> joinLaunch(int& argc, char**& argv) {
  // One process (no launcher, or a launcher of one) needs no MPI at all.
  const int launched = launcherProcessCount();
  if (launched == 1 || (launched == 0 && !std::getenv("PMIX_RANK"))) return oneProcessLaunch();
  int provided = MPI_THREAD_SINGLE;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  if (provided < MPI_THREAD_SERIALIZED) {
    MPI_Finalize();
    throw std::runtime_error(
        "this MPI library does not allow MPI calls from a second thread (MPI_THREAD_SERIALIZED), which rank 0's "
        "work dispatcher needs");
  }
  return std::make_unique<MpiLaunch>();
}

}  // namespace keylight::cli
