#include "core/train/distributed.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <vector>

#include "runtime/error.hpp"

#ifdef RAYONET_WITH_MPI
// The C API only: Open MPI's and MPICH's C++ bindings are deprecated and not warning-free.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace rayonet {

void Communicator::allreduce_sum_buckets(std::size_t n, std::size_t bucket,
                                         const std::function<void(std::size_t, std::size_t, float*)>& fill,
                                         const std::function<void(std::size_t, std::size_t, const float*)>& done,
                                         const char* what) {
  // Without non-blocking collectives: one bucket after the other.
  if (bucket == 0) bucket = n;
  std::vector<float> buf(std::min(n, bucket));
  for (std::size_t off = 0; off < n; off += bucket) {
    const std::size_t count = std::min(bucket, n - off);
    fill(off, count, buf.data());
    allreduce_sum(buf.data(), count, what);
    done(off, count, buf.data());
  }
}

namespace {

class SingleProcess final : public Communicator {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  int local_rank() const override { return 0; }
  std::string backend() const override { return "single"; }
  void allreduce_sum(float*, std::size_t, const char*) override {}
  void allreduce_sum(double*, std::size_t, const char*) override {}
  void broadcast(void*, std::size_t, int, const char*) override {}
  void barrier(const char*) override {}
  [[noreturn]] void abort(int code) override { std::exit(code); }
  void allreduce_sum_buckets(std::size_t n, std::size_t bucket,
                             const std::function<void(std::size_t, std::size_t, float*)>& fill,
                             const std::function<void(std::size_t, std::size_t, const float*)>& done,
                             const char* what) override {
    Communicator::allreduce_sum_buckets(n, bucket, fill, done, what);
  }
};

bool env_set(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0';
}

#ifdef RAYONET_WITH_MPI

using Clock = std::chrono::steady_clock;

// Ends the process when a collective has run longer than the timeout. It never calls MPI
// (MPI is initialised MPI_THREAD_FUNNELED): it prints and exits, and mpirun then ends the
// other ranks.
class Watchdog {
 public:
  Watchdog(double timeout_s, int rank, int size) : timeout_s_(timeout_s), rank_(rank), size_(size) {
    if (timeout_s_ > 0) thread_ = std::thread([this] { loop(); });
  }
  ~Watchdog() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  void enter(const char* what) {
    std::lock_guard<std::mutex> lock(mutex_);
    what_ = what;
    since_ = Clock::now();
    active_ = true;
  }
  void leave() {
    std::lock_guard<std::mutex> lock(mutex_);
    active_ = false;
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!quit_) {
      wake_.wait_for(lock, std::chrono::milliseconds(200));
      if (quit_ || !active_) continue;
      const double s = std::chrono::duration<double>(Clock::now() - since_).count();
      if (s < timeout_s_) continue;
      std::fprintf(stderr,
                   "\nrayonet: rank %d of %d: MPI %s has not finished after %.0f s (--mpi-timeout): another rank has "
                   "probably died or hangs. Ending the job; continue it from the run folder's last checkpoint with "
                   "--resume.\n",
                   rank_, size_, what_.c_str(), s);
      std::fflush(stderr);
      std::_Exit(3);
    }
  }

  double timeout_s_;
  int rank_, size_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread thread_;
  bool quit_ = false, active_ = false;
  std::string what_;
  Clock::time_point since_;
};

void check(int rc, const char* call, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  throw Error(std::string("MPI ") + call + " (" + what + ") failed: " + std::string(text, static_cast<std::size_t>(len)) +
              "; another rank has probably died");
}

// MPI_Finalize at exit, after everything that used MPI.
struct MpiSession {
  ~MpiSession() {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized) MPI_Finalize();
  }
};

class MpiCommunicator final : public Communicator {
 public:
  explicit MpiCommunicator(double timeout_s) {
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
      int provided = 0;
      MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
      static MpiSession session;
    }
    MPI_Comm_dup(MPI_COMM_WORLD, &comm_);
    MPI_Comm_set_errhandler(comm_, MPI_ERRORS_RETURN);
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
    MPI_Comm local;
    MPI_Comm_split_type(comm_, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local);
    MPI_Comm_rank(local, &local_rank_);
    MPI_Comm_free(&local);
    watchdog_ = std::make_unique<Watchdog>(timeout_s, rank_, size_);
  }
  ~MpiCommunicator() override {
    watchdog_.reset();
    MPI_Comm_free(&comm_);
  }

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  int local_rank() const override { return local_rank_; }
  std::string backend() const override { return "mpi"; }

  void allreduce_sum(float* values, std::size_t n, const char* what) override {
    Guard g(*watchdog_, what);
    for (std::size_t off = 0; off < n; off += kMaxCount) {
      const int count = static_cast<int>(std::min(kMaxCount, n - off));
      check(MPI_Allreduce(MPI_IN_PLACE, values + off, count, MPI_FLOAT, MPI_SUM, comm_), "MPI_Allreduce", what);
    }
  }
  void allreduce_sum(double* values, std::size_t n, const char* what) override {
    Guard g(*watchdog_, what);
    for (std::size_t off = 0; off < n; off += kMaxCount) {
      const int count = static_cast<int>(std::min(kMaxCount, n - off));
      check(MPI_Allreduce(MPI_IN_PLACE, values + off, count, MPI_DOUBLE, MPI_SUM, comm_), "MPI_Allreduce", what);
    }
  }
  void broadcast(void* bytes, std::size_t n, int root, const char* what) override {
    Guard g(*watchdog_, what);
    char* p = static_cast<char*>(bytes);
    for (std::size_t off = 0; off < n; off += kMaxCount) {
      const int count = static_cast<int>(std::min(kMaxCount, n - off));
      check(MPI_Bcast(p + off, count, MPI_BYTE, root, comm_), "MPI_Bcast", what);
    }
  }
  void barrier(const char* what) override {
    Guard g(*watchdog_, what);
    check(MPI_Barrier(comm_), "MPI_Barrier", what);
  }
  [[noreturn]] void abort(int code) override {
    std::fflush(stderr);
    std::fflush(stdout);
    MPI_Abort(MPI_COMM_WORLD, code);
    std::_Exit(code);
  }

  // Two host buffers: bucket k is summed by MPI_Iallreduce while bucket k + 1 is filled.
  void allreduce_sum_buckets(std::size_t n, std::size_t bucket,
                             const std::function<void(std::size_t, std::size_t, float*)>& fill,
                             const std::function<void(std::size_t, std::size_t, const float*)>& done,
                             const char* what) override {
    if (bucket == 0 || bucket > kMaxCount) bucket = kMaxCount;
    const std::size_t len = std::min(n, bucket);
    std::vector<float> buf[2] = {std::vector<float>(len), std::vector<float>(len)};
    Guard g(*watchdog_, what);
    MPI_Request pending = MPI_REQUEST_NULL;
    std::size_t pending_off = 0, pending_count = 0;
    int which = 0;
    const auto finish = [&] {
      if (pending == MPI_REQUEST_NULL) return;
      check(MPI_Wait(&pending, MPI_STATUS_IGNORE), "MPI_Wait(MPI_Iallreduce)", what);
      done(pending_off, pending_count, buf[1 - which].data());
    };
    for (std::size_t off = 0; off < n; off += bucket) {
      const std::size_t count = std::min(bucket, n - off);
      fill(off, count, buf[which].data());
      finish();
      check(MPI_Iallreduce(MPI_IN_PLACE, buf[which].data(), static_cast<int>(count), MPI_FLOAT, MPI_SUM, comm_,
                           &pending),
            "MPI_Iallreduce", what);
      pending_off = off;
      pending_count = count;
      which = 1 - which;
    }
    finish();
  }

 private:
  static constexpr std::size_t kMaxCount = static_cast<std::size_t>(INT_MAX / 2);
  struct Guard {
    Watchdog& w;
    Guard(Watchdog& watchdog, const char* what) : w(watchdog) { w.enter(what); }
    ~Guard() { w.leave(); }
  };
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, size_ = 1, local_rank_ = 0;
  std::unique_ptr<Watchdog> watchdog_;
};

#endif

}  // namespace

bool launched_by_mpi() {
  return env_set("OMPI_COMM_WORLD_SIZE") || env_set("PMIX_RANK") || env_set("PMI_RANK") || env_set("PMI_SIZE");
}

bool built_with_mpi() {
#ifdef RAYONET_WITH_MPI
  return true;
#else
  return false;
#endif
}

std::shared_ptr<Communicator> single_process_communicator() { return std::make_shared<SingleProcess>(); }

std::shared_ptr<Communicator> make_communicator(double timeout_s) {
#ifdef RAYONET_WITH_MPI
  if (launched_by_mpi()) return std::make_shared<MpiCommunicator>(timeout_s);
#else
  (void)timeout_s;
  if (launched_by_mpi() && std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr &&
      std::string(std::getenv("OMPI_COMM_WORLD_SIZE")) != "1")
    throw Error("this rayonet was built without MPI (-DRAYONET_MPI=OFF) but was launched by mpirun with " +
                std::string(std::getenv("OMPI_COMM_WORLD_SIZE")) + " ranks; rebuild with -DRAYONET_MPI=ON");
#endif
  return single_process_communicator();
}

}  // namespace rayonet
