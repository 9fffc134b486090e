#include "experiments/job_pool.hpp"

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include "common/error.hpp"

#ifdef FIZZY_HAVE_MPI
#include <mpi.h>
#endif

namespace fizzy::experiments {

namespace {

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  return std::atoi(v);
}

// Rank 0's answer to the launcher's SIGTERM (see job_pool.hpp). Fixed buffers, access(),
// write() and _exit() only: a signal handler may call nothing that allocates or locks.
// Files being written at that moment are left as *.tmp beside the intact originals.
struct StopAdvice {
  char probe[4096] = {};
  char if_present[2048] = {};
  char if_absent[2048] = {};
};
StopAdvice g_advice;
volatile std::sig_atomic_t g_advice_set = 0;
constexpr char kStopDefault[] =
    "fizzy: the MPI run was stopped by its launcher (a rank died or the job was cancelled)\n";

void copy_bounded(char* to, std::size_t n, const std::string& from) {
  const std::size_t k = std::min(n - 1, from.size());
  std::memcpy(to, from.data(), k);
  to[k] = '\0';
}

[[maybe_unused]] void on_launcher_stop(int) {
  const char* msg = kStopDefault;
  if (g_advice_set) msg = ::access(g_advice.probe, F_OK) == 0 ? g_advice.if_present : g_advice.if_absent;
  const ssize_t ignored = ::write(STDERR_FILENO, msg, std::strlen(msg));
  (void)ignored;
  ::_exit(1);
}

// Test hook (docs/reliability.md, "Kills"): FIZZY_KILL_RANK_AT_JOB=R:N makes rank R (> 0)
// send itself SIGKILL just before its N-th job (N >= 1, counted over the whole run): a rank
// dying mid-generation, at a point a test can choose.
[[maybe_unused]] void rank_kill_point(int rank, long job) {
  const char* spec = std::getenv("FIZZY_KILL_RANK_AT_JOB");
  if (spec == nullptr || *spec == '\0') return;
  char* end = nullptr;
  const long r = std::strtol(spec, &end, 10);
  if (*end != ':') return;
  const long n = std::strtol(end + 1, nullptr, 10);
  if (r == rank && n == job) std::raise(SIGKILL);
}

nlohmann::json run_caught(const Work& work, const nlohmann::json& job) {
  try {
    return {{"ok", work(job)}};
  } catch (const std::exception& e) {
    return {{"error", e.what()}};
  }
}

nlohmann::json unwrap(const nlohmann::json& r, std::size_t index, std::string* error) {
  if (r.contains("error")) {
    if (error->empty()) *error = "job " + std::to_string(index) + ": " + r.at("error").get<std::string>();
    return nullptr;
  }
  return r.at("ok");
}

#ifdef FIZZY_HAVE_MPI
constexpr int kStop = 0;
constexpr int kBatch = 1;

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}

// Rank 0 → all: a command and its payload.
std::int64_t broadcast(int command, std::string* payload) {
  std::int64_t header[2] = {command, static_cast<std::int64_t>(payload->size())};
  check(MPI_Bcast(header, 2, MPI_INT64_T, 0, MPI_COMM_WORLD), "broadcast");
  payload->resize(static_cast<std::size_t>(header[1]));
  if (header[1] > 0) {
    check(MPI_Bcast(payload->data(), static_cast<int>(header[1]), MPI_CHAR, 0, MPI_COMM_WORLD), "broadcast");
  }
  return header[0];
}
#endif

}  // namespace

JobPool::JobPool(Work work) : work_(std::move(work)) {}
JobPool::JobPool(Work work, int rank, int size) : work_(std::move(work)), rank_(rank), size_(size) {}

std::vector<nlohmann::json> JobPool::run(const std::vector<nlohmann::json>& jobs, const OnResult& on_result) {
  if (rank_ != 0) throw std::logic_error("JobPool::run on a rank other than 0");
  ++stats_.batches;
  stats_.jobs += static_cast<long>(jobs.size());
  std::vector<nlohmann::json> results(jobs.size());
  std::string error;
  if (size_ == 1) {
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      results[i] = unwrap(run_caught(work_, jobs[i]), i, &error);
      if (error.empty() && on_result) on_result(i, results[i]);
    }
    if (!error.empty()) throw std::runtime_error(error);
    return results;
  }
#ifdef FIZZY_HAVE_MPI
  std::string payload = nlohmann::json(jobs).dump();
  stats_.bytes_sent += static_cast<std::int64_t>(payload.size() + 2 * sizeof(std::int64_t));
  broadcast(kBatch, &payload);
  std::size_t remote_left = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) remote_left += (i % size_ != 0) ? 1 : 0;
  std::vector<char> arrived(jobs.size(), 0);
  auto take = [&](const MPI_Status& probe) {
    int bytes = 0;
    check(MPI_Get_count(&probe, MPI_CHAR, &bytes), "count");
    std::string text(static_cast<std::size_t>(bytes), '\0');
    check(MPI_Recv(text.data(), bytes, MPI_CHAR, probe.MPI_SOURCE, probe.MPI_TAG, MPI_COMM_WORLD,
                   MPI_STATUS_IGNORE), "receive");
    stats_.bytes_received += bytes;
    const auto i = static_cast<std::size_t>(probe.MPI_TAG);
    if (i >= jobs.size() || arrived[i]) throw std::runtime_error("MPI: unexpected result tag");
    arrived[i] = 1;
    --remote_left;
    results[i] = unwrap(nlohmann::json::parse(text), i, &error);
    if (results[i].is_null() == false && on_result) on_result(i, results[i]);
  };
  auto drain = [&] {
    int flag = 1;
    while (remote_left > 0) {
      MPI_Status st;
      check(MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st), "probe");
      if (!flag) return;
      take(st);
    }
  };
  for (std::size_t i = 0; i < jobs.size(); i += static_cast<std::size_t>(size_)) {
    results[i] = unwrap(run_caught(work_, jobs[i]), i, &error);
    if (!results[i].is_null() && on_result) on_result(i, results[i]);
    drain();  // store what the other ranks finished meanwhile
  }
  while (remote_left > 0) {
    MPI_Status st;
    check(MPI_Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &st), "probe");
    take(st);
  }
  if (!error.empty()) throw std::runtime_error(error);
  return results;
#else
  throw std::logic_error("JobPool with several ranks in a build without MPI");
#endif
}

void JobPool::set_stop_advice(const std::string& probe, const std::string& if_present,
                              const std::string& if_absent) {
  g_advice_set = 0;
  copy_bounded(g_advice.probe, sizeof g_advice.probe, probe);
  copy_bounded(g_advice.if_present, sizeof g_advice.if_present, if_present + "\n");
  copy_bounded(g_advice.if_absent, sizeof g_advice.if_absent, if_absent + "\n");
  g_advice_set = 1;
}

void JobPool::serve() {
#ifdef FIZZY_HAVE_MPI
  long served = 0;
  for (;;) {
    std::string payload;
    if (broadcast(kStop, &payload) == kStop) return;
    const nlohmann::json jobs = nlohmann::json::parse(payload);
    for (std::size_t i = static_cast<std::size_t>(rank_); i < jobs.size(); i += static_cast<std::size_t>(size_)) {
      rank_kill_point(rank_, ++served);
      const std::string text = run_caught(work_, jobs[i]).dump();
      check(MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, 0, static_cast<int>(i),
                     MPI_COMM_WORLD), "send");
    }
  }
#endif
}

void JobPool::stop() {
#ifdef FIZZY_HAVE_MPI
  if (size_ > 1) {
    std::string none;
    broadcast(kStop, &none);
  }
#endif
}

bool launched_by_mpi() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") || std::getenv("PMI_SIZE");
}

int launcher_rank() {
  return env_int("OMPI_COMM_WORLD_RANK", env_int("PMIX_RANK", env_int("PMI_RANK", 0)));
}

bool built_with_mpi() {
#ifdef FIZZY_HAVE_MPI
  return true;
#else
  return false;
#endif
}

void run_with_ranks(const Work& work, const std::function<void(JobPool&)>& driver) {
  if (!launched_by_mpi()) {
    JobPool pool(work);
    driver(pool);
    return;
  }
#ifdef FIZZY_HAVE_MPI
  int provided = 0;
  check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "init");
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  JobPool pool(work, rank, size);
  if (rank == 0 && size > 1) {
    struct sigaction sa = {};
    sa.sa_handler = on_launcher_stop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, nullptr);
  }
  if (rank != 0) {
    pool.serve();
    MPI_Finalize();
    return;
  }
  try {
    driver(pool);
  } catch (...) {
    pool.stop();
    MPI_Finalize();
    throw;
  }
  pool.stop();
  MPI_Finalize();
#else
  if (env_int("OMPI_COMM_WORLD_SIZE", env_int("PMI_SIZE", 1)) > 1) {
    throw InputError("this fizzy was built without MPI (find_package(MPI) failed); run it without mpirun");
  }
  JobPool pool(work);
  driver(pool);
#endif
}

}  // namespace fizzy::experiments
