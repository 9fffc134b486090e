#pragma once
// Where design evaluations run: this process, or the ranks of an MPI job (issue 12 §2).
// Following pagmo2's batch fitness evaluator, *what* is evaluated (a job: a JSON object
// with a "kind", run by experiments/jobs.hpp's run_job) is separated from *where*: the
// pool scatters the jobs of one batch (a generation's designs, a study's designs) over the
// ranks and gathers their results on rank 0, which alone runs the optimizer and writes.
//
// A job's result depends only on the job (every random choice is seeded inside it), so a
// run gives byte-identical results for any number of ranks and threads. Assignment is
// static (job i on rank i mod K) and rank 0 computes its share too.
//
// Protocol (MPI_COMM_WORLD, all messages JSON text):
//   rank 0 → all   MPI_Bcast  int64[2] {command, bytes}   command 1: a batch, 0: stop
//   rank 0 → all   MPI_Bcast  the batch, a JSON array of jobs
//   rank r → 0     MPI_Send   tag i: job i's result, {"ok": result} or {"error": message}
// Rank 0 stores each result as it arrives (on_result), so a run killed mid-batch loses only
// the jobs in flight. A rank that dies ends the job: the launcher (mpirun, srun) stops the
// others with SIGTERM, and rank 0 answers it with one line saying what is left on disk and
// how to continue (set_stop_advice). The files rank 0 wrote are all atomic, so the
// checkpoint stays intact and a resume under any number of ranks finishes the run.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace fizzy::experiments {

// Runs one job where it lands (see jobs.hpp). Throws on failure.
using Work = std::function<nlohmann::json(const nlohmann::json& job)>;
// Rank 0: job i's result, in arrival order.
using OnResult = std::function<void(std::size_t index, const nlohmann::json& result)>;

struct JobPoolStats {
  long batches = 0;              // run() calls
  long jobs = 0;                 // jobs run, all ranks
  std::int64_t bytes_sent = 0;   // payload bytes broadcast by rank 0 (headers included)
  std::int64_t bytes_received = 0;  // result bytes received by rank 0 from other ranks
};

class JobPool {
 public:
  // A single-process pool (no MPI).
  explicit JobPool(Work work);

  int size() const { return size_; }
  int rank() const { return rank_; }
  // Rank 0 only: runs jobs[i] on rank i mod size(), returns the results in job order.
  // A job that failed on any rank throws std::runtime_error with its message (after every
  // result of the batch has been collected, so the ranks stay in step).
  std::vector<nlohmann::json> run(const std::vector<nlohmann::json>& jobs, const OnResult& on_result = {});
  const JobPoolStats& stats() const { return stats_; }

  // What rank 0 prints (one line) if the launcher stops the run, e.g. because another rank
  // died: `if_present` when the file `probe` exists by then (typically a checkpoint), else
  // `if_absent`. Only MPI runs install the handler; elsewhere this only stores the text.
  void set_stop_advice(const std::string& probe, const std::string& if_present, const std::string& if_absent);

  // The MPI side (jobs.cpp has none of it). Not for direct use: see run_with_ranks.
  JobPool(Work work, int rank, int size);
  void serve();   // ranks > 0: run batches until rank 0 stops
  void stop();    // rank 0: release the other ranks

 private:
  Work work_;
  int rank_ = 0, size_ = 1;
  JobPoolStats stats_;
};

// True when this process was started by mpirun/srun (OpenMPI, PMIx or PMI environment).
bool launched_by_mpi();
// The rank from the launcher's environment (0 when not launched by MPI); usable before
// MPI is initialized, e.g. to print an input error once.
int launcher_rank();
// True when this build has MPI (find_package(MPI) succeeded).
bool built_with_mpi();

// Runs `driver` on rank 0 with a pool over all ranks; the other ranks serve its jobs and
// return when the driver returns or throws (the exception is rethrown on rank 0 only).
// Without mpirun: driver(JobPool(work)). Launched by mpirun on a build without MPI and more
// than one rank: InputError.
void run_with_ranks(const Work& work, const std::function<void(JobPool&)>& driver);

}  // namespace fizzy::experiments
