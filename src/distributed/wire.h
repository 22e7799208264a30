#pragma once
// A job's result as bytes, for the messages between MPI ranks (distributed/cluster.h): every
// field of JobResult, doubles bit-exact, so a result simulated on a worker rank is the one the
// same job gives in rank 0's own process (test: WireTest.*).

#include "batch/engine.h"

#include <string>

namespace feedtune::wire {

std::string encode(const JobResult& result);
/// Throws std::runtime_error on bytes encode() did not write.
JobResult decode(const std::string& bytes);

}  // namespace feedtune::wire
