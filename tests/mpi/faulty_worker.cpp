// A worker rank that fails on purpose, for the MPI tests (tests/mpi_test.cpp), started beside
// a real feedtune rank 0 in one MPI job:
//   mpirun -n 1 feedtune batch STUDY ... : -n 2 feedtune_faulty_worker MODE JOB STUDY
// It serves the study's jobs as feedtune's own workers do, except job JOB: MODE "throw" throws
// from the job (a simulation that fails on the worker), "abort" kills the rank (a dead node).

#include "distributed/cluster.h"
#include "io/study_json.h"

#include <cstdlib>
#include <stdexcept>
#include <string>

int main(int argc, char** argv) {
  const feedtune::cluster::Session mpi(argc, argv);
  if (argc != 4 || !feedtune::cluster::is_worker()) return 2;
  const std::string mode = argv[1];
  const int failing = std::atoi(argv[2]);
  const feedtune::Study study = feedtune::load_study(argv[3]);
  feedtune::cluster::serve(
      [&](int index, const std::vector<double>&) {
        if (index == failing) {
          if (mode == "abort") std::abort();
          throw std::runtime_error("injected failure of job " + std::to_string(index));
        }
        return study.jobs.at(static_cast<std::size_t>(index));
      },
      1, study.jobs);
  return 0;
}
