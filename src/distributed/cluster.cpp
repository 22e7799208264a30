#include "distributed/cluster.h"

#include <cstdlib>
#include <string>

#if FEEDTUNE_HAVE_MPI
#include "distributed/wire.h"

#include <mpi.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#endif

namespace feedtune::cluster {

namespace {

int g_rank = 0;
int g_size = 1;
bool g_active = false;
[[maybe_unused]] bool g_initialised = false;  // MPI_Init ran: the Session finalises

// Ranks the launcher started, from its environment; 1 when none says more.
int launched_ranks() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"}) {
    if (const char* v = std::getenv(name)) return std::atoi(v);
  }
  // srun sets SLURM_NTASKS for the job step; SLURM_PROCID only inside a step's task.
  if (std::getenv("SLURM_PROCID") != nullptr) {
    if (const char* v = std::getenv("SLURM_NTASKS")) return std::atoi(v);
  }
  return 1;
}

}  // namespace

bool active() { return g_active; }
int rank() { return g_rank; }
int size() { return g_size; }
bool distributes() { return g_active && g_rank == 0; }
bool is_worker() { return g_active && g_rank > 0; }

#if !FEEDTUNE_HAVE_MPI

Session::Session(int&, char**&) {
  if (launched_ranks() > 1) {
    // Every rank would run the whole command and write the same files: refuse loudly.
    std::fputs(
        "feedtune: error: started as one of several MPI ranks, but this build has no MPI "
        "(configure with MPI installed: README \"Running over MPI\")\n",
        stderr);
    std::exit(2);
  }
}
Session::~Session() = default;
BatchSummary run_remote(const std::vector<BatchJob>&, const std::vector<bool>&,
                        const BatchOptions&) {
  std::abort();  // distributes() is false: run_batch never gets here
}
void serve(const JobFactory&, int, const std::vector<BatchJob>&) { std::abort(); }
void release_workers() {}

#else

namespace {

// Message tags. Payloads: kHello int32 slots, uint64 input digest; kTask int64 id, int32 job,
// doubles parameters; kResult int64 id, then wire::encode(JobResult); kRelease and kReleased empty.
constexpr int kHello = 1;
constexpr int kTask = 2;
constexpr int kResult = 3;
constexpr int kRelease = 4;
constexpr int kReleased = 5;  // a worker's answer to kRelease: it sends nothing more

// Breaking MPI's contract (a lost message, a failed call) leaves no result to report.
[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "feedtune: fatal: rank %d: %s\n", g_rank, what.c_str());
  MPI_Abort(MPI_COMM_WORLD, 1);
  std::abort();
}

template <class T>
void put(std::string& bytes, const T& value) {
  bytes.append(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <class T>
T take(const std::string& bytes, std::size_t& at) {
  if (at + sizeof(T) > bytes.size()) fail("a message shorter than its fields");
  T value;
  std::memcpy(&value, bytes.data() + at, sizeof(T));
  at += sizeof(T);
  return value;
}

void send(const std::string& bytes, int to, int tag) {
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    fail("a message over 2 GiB");
  MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, to, tag, MPI_COMM_WORLD);
}

// Receives the message `status` announced (MPI_Iprobe found it).
std::string receive(const MPI_Status& probed) {
  int count = 0;
  MPI_Get_count(&probed, MPI_BYTE, &count);
  std::string bytes(static_cast<std::size_t>(count), '\0');
  MPI_Status status;
  MPI_Recv(bytes.data(), count, MPI_BYTE, probed.MPI_SOURCE, probed.MPI_TAG, MPI_COMM_WORLD,
           &status);
  return bytes;
}

// How long a thread with nothing to do waits before it polls MPI again: 10 us right after a
// message (the next one, a result or a task, usually follows soon), doubling while nothing
// comes, up to 100 us: a message from another rank waits at most that long, and an idle rank
// wakes 10^4 times a second, about 1% of a core. `wake`, when given, ends the wait early for
// what this rank's own threads do (rank 0: a caller queued tasks; a worker: a result is ready).
class Backoff {
 public:
  void reset() { wait_ = kFirst; }
  void wait(std::unique_lock<std::mutex>& lock, std::condition_variable* wake = nullptr) {
    if (wake) {
      wake->wait_for(lock, wait_);
    } else {
      lock.unlock();
      std::this_thread::sleep_for(wait_);
      lock.lock();
    }
    wait_ = std::min(2 * wait_, kLongest);
  }

 private:
  static constexpr std::chrono::microseconds kFirst{10}, kLongest{100};
  std::chrono::microseconds wait_ = kFirst;
};

// Tasks a worker holds beyond its threads, so that a thread finishing a job finds the next
// one on the worker instead of waiting a round trip to rank 0 for it.
constexpr int kLookahead = 1;

// FNV-1a over the jobs' scenario documents, in order: equal on every rank that read the same
// input with the same build.
std::uint64_t digest(const std::vector<BatchJob>& jobs) {
  std::uint64_t h = 14695981039346656037ull;
  for (const BatchJob& job : jobs) {
    for (const char c : job.document + '\x1e') {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ull;
    }
  }
  return h;
}

[[noreturn]] void refuse_input(int worker) {
  std::fprintf(
      stderr,
      "feedtune: error: rank %d read other input than rank 0 (its jobs' scenarios differ): "
      "every rank must see the same files (a shared folder, or the same copies on every "
      "node) and run the same feedtune build\n",
      worker);
  MPI_Abort(MPI_COMM_WORLD, 2);
  std::abort();
}

// ---- rank 0 ----

struct Call {  // one run_remote call, shared with the tasks it queued
  std::deque<JobResult> inbox;
  bool abandoned = false;
  std::condition_variable wake;
};

struct Task {
  std::int64_t id = 0;
  int job = 0;
  std::shared_ptr<Call> call;
  std::shared_ptr<const std::vector<double> > parameters;
};

class Dispatcher {
 public:
  static Dispatcher& instance() {
    static Dispatcher d;
    return d;
  }

  BatchSummary run(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                   const BatchOptions& options) {
    auto call = std::make_shared<Call>();
    auto parameters = std::make_shared<const std::vector<double> >(options.job_parameters);
    int outstanding = 0;
    const std::uint64_t input = digest(jobs);
    std::unique_lock lock(mutex_);
    start_locked();
    if (!input_) input_ = input;
    if (*input_ != input) fail("run_remote called on jobs of another input");
    for (int w = 1; w < g_size; ++w) {
      if (worker_input_[static_cast<std::size_t>(w)] &&
          *worker_input_[static_cast<std::size_t>(w)] != input)
        refuse_input(w);
    }
    for (const BatchJob& job : jobs) {
      if (!skip.empty() && skip[static_cast<std::size_t>(job.index)]) continue;
      queued_.push_back({next_id_++, job.index, call, parameters});
      ++outstanding;
    }
    queued_wake_.notify_one();
    BatchSummary summary;
    while (outstanding > 0) {
      if ((options.cancel && options.cancel->load()) || !summary.callback_error.empty()) {
        abandon_locked(call);
        summary.cancelled = summary.callback_error.empty();
        break;
      }
      if (call->inbox.empty()) {
        call->wake.wait_for(lock, std::chrono::milliseconds(20));
        continue;
      }
      JobResult result = std::move(call->inbox.front());
      call->inbox.pop_front();
      --outstanding;
      lock.unlock();
      try {
        if (options.on_finished) options.on_finished(result);
      } catch (const std::exception& e) {
        summary.callback_error = e.what();
      } catch (...) {
        summary.callback_error = "unknown exception";
      }
      ++summary.finished;
      lock.lock();
    }
    return summary;
  }

  void release() {
    std::unique_lock lock(mutex_);
    if (!thread_.joinable()) {
      if (!released_) release_locked();
      return;
    }
    stopping_ = true;
    lock.unlock();
    thread_.join();
  }

 private:
  void start_locked() {
    if (thread_.joinable() || released_) return;
    slots_.assign(static_cast<std::size_t>(g_size), 0);
    worker_input_.assign(static_cast<std::size_t>(g_size), std::nullopt);
    thread_ = std::thread([this] { loop(); });
  }

  // Drops the call's queued tasks; those in flight are forgotten (their results are ignored).
  void abandon_locked(const std::shared_ptr<Call>& call) {
    call->abandoned = true;
    std::erase_if(queued_, [&](const Task& t) { return t.call == call; });
  }

  // Tells every worker to leave, then receives (and drops) what the workers that said hello
  // send until each has answered: after an interrupt a worker may be blocked sending a result
  // too large for MPI's eager protocol, which no one would receive; it would never see the
  // release, and every rank's MPI_Finalize would wait for it. A worker that had not said hello
  // has no task, so nothing large to send: its hello and answer are small and need no wait.
  void release_locked() {
    for (int w = 1; w < g_size; ++w) send({}, w, kRelease);
    released_ = true;
    std::vector<bool> awaited(static_cast<std::size_t>(g_size), false);
    for (std::size_t w = 1; w < worker_input_.size() && w < awaited.size(); ++w)
      awaited[w] = worker_input_[w].has_value();
    while (std::find(awaited.begin(), awaited.end(), true) != awaited.end()) {
      MPI_Status status;
      MPI_Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &status);
      receive(status);
      if (status.MPI_TAG == kReleased) awaited[static_cast<std::size_t>(status.MPI_SOURCE)] = false;
    }
  }

  void loop() {
    Backoff backoff;
    std::unique_lock lock(mutex_);
    while (!stopping_) {
      bool busy = assign_locked();
      lock.unlock();
      int flag = 0;
      MPI_Status status;
      MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
      std::string bytes;
      if (flag) bytes = receive(status);
      lock.lock();
      if (flag) {
        busy = true;
        take_message_locked(status, bytes);
      }
      if (busy) {
        backoff.reset();
      } else {
        backoff.wait(lock, &queued_wake_);
        if (!queued_.empty()) backoff.reset();
      }
    }
    release_locked();
  }

  // Sends queued tasks to workers with free slots, the lowest rank first; true if any went.
  bool assign_locked() {
    bool sent = false;
    for (int w = 1; w < g_size && !queued_.empty(); ++w) {
      while (slots_[static_cast<std::size_t>(w)] > 0 && !queued_.empty()) {
        Task task = std::move(queued_.front());
        queued_.pop_front();
        std::string bytes;
        put(bytes, task.id);
        put(bytes, static_cast<std::int32_t>(task.job));
        for (double p : *task.parameters) put(bytes, p);
        send(bytes, w, kTask);
        --slots_[static_cast<std::size_t>(w)];
        in_flight_.emplace(task.id, std::make_pair(w, std::move(task)));
        sent = true;
      }
    }
    return sent;
  }

  void take_message_locked(const MPI_Status& status, const std::string& bytes) {
    std::size_t at = 0;
    if (status.MPI_TAG == kHello) {
      const auto w = static_cast<std::size_t>(status.MPI_SOURCE);
      slots_[w] += take<std::int32_t>(bytes, at);
      worker_input_[w] = take<std::uint64_t>(bytes, at);
      if (input_ && *worker_input_[w] != *input_) refuse_input(status.MPI_SOURCE);
      return;
    }
    if (status.MPI_TAG != kResult) fail(fmt::format("unexpected message tag {}", status.MPI_TAG));
    const auto id = take<std::int64_t>(bytes, at);
    const auto it = in_flight_.find(id);
    if (it == in_flight_.end())
      fail(fmt::format("a result for task {}, which is not in flight", id));
    ++slots_[static_cast<std::size_t>(it->second.first)];
    const std::shared_ptr<Call> call = it->second.second.call;
    in_flight_.erase(it);
    if (call->abandoned) return;
    call->inbox.push_back(wire::decode(bytes.substr(at)));
    call->wake.notify_one();
  }

  std::mutex mutex_;
  std::condition_variable queued_wake_;  // run() queued tasks: the dispatcher sends them at once
  std::thread thread_;
  bool stopping_ = false;
  bool released_ = false;
  std::int64_t next_id_ = 0;
  std::deque<Task> queued_;
  std::map<std::int64_t, std::pair<int, Task> > in_flight_;  // id -> (worker, task)
  std::vector<int> slots_;                                   // free slots per rank (0 for rank 0)
  std::optional<std::uint64_t> input_;                       // digest of the jobs distributed
  std::vector<std::optional<std::uint64_t> > worker_input_;  // each worker's, from its hello
};

}  // namespace

Session::Session(int& argc, char**& argv) {
  if (launched_ranks() <= 1) return;
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  g_initialised = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  if (provided < MPI_THREAD_SERIALIZED)
    fail("the MPI library does not offer MPI_THREAD_SERIALIZED");
  g_active = g_size > 1;
  if (g_rank > 0) {
    // Rank 0 decides when the job ends (module comment); mpirun's SIGKILL still ends a worker.
    std::signal(SIGINT, SIG_IGN);
    std::signal(SIGTERM, SIG_IGN);
  }
}

Session::~Session() {
  if (!g_initialised) return;
  if (g_rank == 0) release_workers();
  MPI_Finalize();
}

BatchSummary run_remote(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                        const BatchOptions& options) {
  return Dispatcher::instance().run(jobs, skip, options);
}

void release_workers() {
  if (distributes()) Dispatcher::instance().release();
}

void serve(const JobFactory& factory, int threads, const std::vector<BatchJob>& jobs) {
  std::mutex mutex;
  std::condition_variable wake, replied;  // a task for the pool; a result for the main thread
  std::deque<std::string> tasks, results;
  bool released = false;
  int running = 0;  // jobs the pool's threads are simulating
  std::vector<std::thread> pool;
  for (int k = 0; k < std::max(1, threads); ++k) {
    pool.emplace_back([&] {
      std::unique_lock lock(mutex);
      while (true) {
        wake.wait(lock, [&] { return released || !tasks.empty(); });
        if (released) return;
        const std::string task = std::move(tasks.front());
        tasks.pop_front();
        ++running;
        lock.unlock();
        std::size_t at = 0;
        const auto id = take<std::int64_t>(task, at);
        const auto job = take<std::int32_t>(task, at);
        std::vector<double> parameters((task.size() - at) / sizeof(double));
        std::memcpy(parameters.data(), task.data() + at, parameters.size() * sizeof(double));
        JobResult result;
        try {
          result = run_job(factory(job, parameters));
        } catch (const std::exception& e) {  // the factory refused the job
          result.index = job;
          result.failed = true;
          result.summary.reason = e.what();
        }
        std::string reply;
        put(reply, id);
        reply += wire::encode(result);
        lock.lock();
        --running;
        results.push_back(std::move(reply));
        replied.notify_one();  // the main thread sends it at once
      }
    });
  }
  std::string hello;
  put(hello, static_cast<std::int32_t>(std::max(1, threads) + kLookahead));
  put(hello, digest(jobs));
  send(hello, 0, kHello);
  Backoff backoff;
  std::unique_lock lock(mutex);
  while (!released) {
    const bool sent = !results.empty();
    while (!results.empty()) {
      const std::string reply = std::move(results.front());
      results.pop_front();
      lock.unlock();
      send(reply, 0, kResult);
      lock.lock();
    }
    lock.unlock();
    int flag = 0;
    MPI_Status status;
    MPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
    std::string bytes;
    if (flag) bytes = receive(status);
    lock.lock();
    if (flag || sent) backoff.reset();
    if (!flag) {
      if (!sent && results.empty()) backoff.wait(lock, &replied);
    } else if (status.MPI_TAG == kTask) {
      tasks.push_back(std::move(bytes));
      wake.notify_one();
    } else if (status.MPI_TAG == kRelease) {
      released = true;
    } else {
      fail(fmt::format("unexpected message tag {}", status.MPI_TAG));
    }
  }
  const bool simulating = running > 0;
  wake.notify_all();
  lock.unlock();
  send({}, 0, kReleased);  // after every send above completed: rank 0 waits for this
  if (simulating) {
    // Rank 0 was interrupted and no longer waits for these jobs: leave without them.
    MPI_Finalize();
    std::_Exit(0);
  }
  for (std::thread& t : pool) t.join();
}

#endif

}  // namespace feedtune::cluster
