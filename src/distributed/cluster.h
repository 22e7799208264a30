#pragma once
// Batch jobs over the ranks of an MPI job (`mpirun -n N feedtune batch|tune ...`, or srun).
//
// Rank 0 runs the command as a single process would: it reads and checks the input, owns the
// output files and the checkpoint, and runs the study or the tuning search. Its run_batch calls
// (batch/engine.h, with BatchOptions::distributable) do not simulate: they queue the jobs, and
// a dispatcher thread hands them out to the worker ranks as their slots free up (jobs differ
// in cost by orders of magnitude: early aborts), then gives each caller its results. A worker
// reads the same input files, rebuilds a job from its index and parameters with the command's
// job factory, runs it (batch/engine.h run_job: a throwing job is a failed result) on one of
// its threads and sends the result back, bit-exact (distributed/wire.h). So the results are
// the single process's, whatever the ranks and threads.
//
// Only rank 0's dispatcher thread and a worker's main thread call MPI (MPI_THREAD_SERIALIZED).
// Interruption: rank 0 stops queueing, drops the jobs in flight (mpirun forwards SIGINT as
// SIGTERM to every rank and kills them a few seconds later: their results would not come) and
// writes its partial results; the checkpoint holds every finished job. Workers ignore SIGINT
// and SIGTERM and leave when rank 0 releases them.
//
// A process not started as one of several ranks (no launcher, or one rank), and every process
// of a build without MPI (CMake FEEDTUNE_MPI), is a single process: active() is false.

#include "batch/engine.h"

#include <functional>
#include <vector>

namespace feedtune::cluster {

/// Lives for main()'s lifetime. Starts MPI when the launcher's environment (Open MPI's
/// OMPI_COMM_WORLD_SIZE, PMI_SIZE, or Slurm's SLURM_NTASKS under srun) says this is one of
/// several ranks; on rank 0 its destructor releases the workers, then MPI is finalised.
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

/// True in a process of an MPI job of several ranks.
bool active();
int rank();
int size();
/// True on rank 0 of an active job: run_batch sends distributable jobs to the workers.
bool distributes();
/// True on the other ranks: the command serves jobs (serve) instead of running itself.
bool is_worker();

/// Rank 0: runs the jobs not marked in `skip` on the workers (see the header comment).
/// `options.on_finished` is called in the calling thread, serialised, in arrival order.
/// Several threads may call it at once (the tuner's concurrent runs).
BatchSummary run_remote(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                        const BatchOptions& options);

/// A worker's job i from the parameters rank 0 sent (BatchOptions::job_parameters).
using JobFactory = std::function<BatchJob(int index, const std::vector<double>& parameters)>;

/// A worker's life: offers `threads` slots to rank 0, runs the jobs it is sent (a factory that
/// throws gives a failed result with its message) until rank 0 releases the workers.
/// `jobs` are the worker's own reading of the input (the study's jobs, the tuning set's): their
/// scenario documents' digest must equal that of the jobs rank 0 distributes, else the job ends
/// (exit 2) naming the rank, since a node that read another version of a file would give other
/// results.
void serve(const JobFactory& factory, int threads, const std::vector<BatchJob>& jobs);

/// Rank 0: ends the workers' serve(). Idempotent; the Session's destructor calls it.
void release_workers();

}  // namespace feedtune::cluster
