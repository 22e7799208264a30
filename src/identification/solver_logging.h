#pragma once
// Where the messages of the libraries under the identification go: Ceres' and glog's (through
// glog) and CHOLMOD's (through SuiteSparse_config's printf hook, used by Ceres' sparse Cholesky
// and its covariance's sparse QR). Never to stdout (which may carry results) and never to log
// files: to stderr, one line each prefixed `ceres:` or `cholmod:`, and nothing at all when quiet.
// glog is initialised once here, so no "Logging before InitGoogleLogging" either.

namespace feedtune {

/// Sets the routing up on first call (glog initialised, its files and own stderr copy off, a
/// sink that prints warnings and errors to stderr; CHOLMOD's printf likewise); every call sets
/// whether anything is printed. Thread-safe to call before solving, not during.
void configure_solver_logging(bool quiet);

/// configure_solver_logging(false) unless it was called already: what the library's estimators
/// call, so the CLI's choice stands and library users get the routing too.
void ensure_solver_logging();

}  // namespace feedtune
