#pragma once
// The batch-means sandwich covariance (README, "Uncertainty"), one implementation for every model
// and both estimators: C = (J'J)^-1 of the whole problem (theta and the shooting states), each
// data residual's influence h_k = C J_k' on theta, the influences times the residuals summed over
// blocks of samples longer than the residuals' correlation length.

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include <functional>
#include <string>
#include <vector>

#include "identification/estimation_support.h"
#include "identification/residual_set.h"

namespace feedtune {

/// A residual block of the problem and where its rows sit in the ResidualSet.
struct ResidualBlock {
  ceres::CostFunction* cost = nullptr;
  std::vector<double*> parameters;  ///< as added to the problem
  std::vector<int> column;          ///< first column of each parameter block; theta's is 0
  int log = 0;
  /// The first `data_rows` residuals are data, the rest (continuity defects) carry no noise. Data
  /// row r is channel r % channels of the sample sample_of(r / channels).
  int data_rows = 0;
  int first_sample = 0;         ///< consecutive samples from here ...
  const int* sample = nullptr;  ///< ... or these (one per sample of the block)
  int sample_of(int group) const { return sample ? sample[group] : first_sample + group; }
};

struct SandwichInput {
  int p = 0;        ///< theta parameters, columns [0, p) of the problem
  int columns = 0;  ///< p + every state block's size
  std::vector<ResidualBlock> blocks;
  const ResidualSet* residuals = nullptr;  ///< raw residuals and presence (the blocks' data rows)
  /// d theta / d phi per parameter: the problem's parameters phi, the covariance's theta.
  std::vector<double> theta_per_phi;
  /// Parameters held where they are (p entries): left out of the covariance, which is that of
  /// the others conditional on them; their own variance is 0.
  std::vector<char> held;
  int free_parameters = 0;  ///< for the white-noise variance's degrees of freedom
  int minimum_block = 1;    ///< shortest block of the batch means [samples]
  double confidence = 0.95;
  int threads = 1;
  std::function<std::string(int)> name;  ///< a parameter's name, for the identifiability check
};

struct SandwichResult {
  CovarianceReport report;
  InformationCheck information;      ///< identifiability, from the same J'J
  Eigen::MatrixXd covariance;        ///< physical units, p x p (batch means)
  Eigen::MatrixXd covariance_white;  ///< physical units, as if the residuals were white
};

/// The covariance of theta. Evaluates every block once (OpenMP over blocks, `threads`). A
/// normal matrix with a zero diagonal entry or a numerically singular one (pivot below 1e-12 of
/// the largest after Jacobi scaling), or fewer than two batch-means blocks, gives a report that
/// is not available, with its reason.
SandwichResult sandwich(const SandwichInput& in);

}  // namespace feedtune
