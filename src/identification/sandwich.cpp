#include "identification/sandwich.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>

namespace feedtune {

SandwichResult sandwich(const SandwichInput& in) {
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  SandwichResult out;
  const int p = in.p;
  const ResidualSet& residuals = *in.residuals;
  const int channels = static_cast<int>(residuals.channels());
  out.covariance = Eigen::MatrixXd::Zero(p, p);
  out.covariance_white = Eigen::MatrixXd::Zero(p, p);
  const auto held = [&](int i) { return in.held[static_cast<std::size_t>(i)] != 0; };

  // Every block's residuals and stacked Jacobian, once (Evaluate is const and does not throw),
  // its theta columns turned from phi into physical units (d r / d theta = (d r / d phi) /
  // (d theta / d phi)), so that a parameter near 0 keeps a usable column; a held parameter's
  // column is dropped (zero).
  struct Evaluated {
    Eigen::VectorXd residual;
    Eigen::MatrixXd jacobian;  // rows x (sum of the block's parameter sizes)
  };
  std::vector<Evaluated> evaluated(in.blocks.size());
  const auto block_count = static_cast<std::ptrdiff_t>(in.blocks.size());
#pragma omp parallel for schedule(dynamic) num_threads(in.threads)
  for (std::ptrdiff_t bi = 0; bi < block_count; ++bi) {
    const ResidualBlock& b = in.blocks[static_cast<std::size_t>(bi)];
    Evaluated& e = evaluated[static_cast<std::size_t>(bi)];
    const int m = b.cost->num_residuals();
    const std::vector<int32_t>& sizes = b.cost->parameter_block_sizes();
    std::vector<RowMatrix> parts;
    std::vector<double*> pointers;
    int width = 0;
    for (const int32_t size : sizes) {
      parts.emplace_back(m, size);
      width += size;
    }
    for (RowMatrix& part : parts) pointers.push_back(part.data());
    e.residual.resize(m);
    b.cost->Evaluate(b.parameters.data(), e.residual.data(), pointers.data());
    e.jacobian.resize(m, width);
    int column = 0;
    for (std::size_t i = 0; i < parts.size(); ++i) {
      e.jacobian.middleCols(column, sizes[i]) = parts[i];
      if (b.column[i] == 0) {
        for (int k = 0; k < p; ++k) {
          if (held(k))
            e.jacobian.col(column + k).setZero();
          else
            e.jacobian.col(column + k) /= in.theta_per_phi[static_cast<std::size_t>(k)];
        }
      }
      column += sizes[i];
    }
  }

  // Normal matrix J'J over theta and every state, for the identifiability check; then held
  // parameters get a unit diagonal (decoupled), Jacobi scaling and the factor.
  const auto global = [&](const ResidualBlock& b, int local) {
    const std::vector<int32_t>& sizes = b.cost->parameter_block_sizes();
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      if (local < sizes[i]) return b.column[i] + local;
      local -= sizes[i];
    }
    return -1;
  };
  std::vector<Eigen::Triplet<double>> triplets;
  for (std::size_t bi = 0; bi < in.blocks.size(); ++bi) {
    const Eigen::MatrixXd& j = evaluated[bi].jacobian;
    const Eigen::MatrixXd jtj = j.transpose().lazyProduct(j);
    for (Eigen::Index r = 0; r < jtj.rows(); ++r) {
      for (Eigen::Index c = 0; c < jtj.cols(); ++c) {
        if (jtj(r, c) != 0.0) {
          triplets.emplace_back(global(in.blocks[bi], static_cast<int>(r)),
                                global(in.blocks[bi], static_cast<int>(c)), jtj(r, c));
        }
      }
    }
  }
  Eigen::SparseMatrix<double> normal(in.columns, in.columns);
  normal.setFromTriplets(triplets.begin(), triplets.end());
  out.information = check_information(normal, p, in.held, in.name);
  out.report.identifiability = out.information.identifiability;
  for (int i = 0; i < p; ++i) {
    if (held(i)) triplets.emplace_back(i, i, 1.0);
  }
  normal.setFromTriplets(triplets.begin(), triplets.end());
  const Eigen::VectorXd diagonal = normal.diagonal();
  if (!(diagonal.minCoeff() > 0.0)) {
    out.report.message =
        "the normal matrix has a zero diagonal entry: a parameter does not enter the residuals at "
        "all";
    return out;
  }
  const Eigen::VectorXd unscale = diagonal.cwiseSqrt().cwiseInverse();
  const Eigen::SparseMatrix<double> scaled = unscale.asDiagonal() * normal * unscale.asDiagonal();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(scaled);
  constexpr double kRankTolerance = 1e-12;  // smallest pivot of the unit-diagonal matrix
  if (ldlt.info() != Eigen::Success ||
      !(ldlt.vectorD().minCoeff() > kRankTolerance * ldlt.vectorD().maxCoeff())) {
    out.report.message =
        "the problem is rank deficient: the logs do not excite every parameter (for example an "
        "axis or carriage that never reverses, which cannot separate its Coulomb friction from "
        "its viscous friction or a constant force)";
    return out;
  }
  // Columns of C for theta: C e_i = S (S J'J S)^-1 S e_i; a held parameter's are zero.
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(in.columns, p);
  for (int i = 0; i < p; ++i) {
    if (!held(i)) rhs(i, i) = unscale[i];
  }
  Eigen::MatrixXd c_theta = unscale.asDiagonal() * ldlt.solve(rhs);  // columns x p
  for (int i = 0; i < p; ++i) {
    if (held(i)) c_theta.row(i).setZero();
  }

  // Influence of every data residual on theta, summed per sample of each log.
  std::vector<Eigen::MatrixXd> psi(residuals.logs());
  for (std::size_t l = 0; l < psi.size(); ++l) {
    psi[l] = Eigen::MatrixXd::Zero(p, static_cast<Eigen::Index>(residuals.raw[l][0].size()));
  }
  std::vector<Eigen::MatrixXd> unit(in.blocks.size());
  std::vector<double> squares(in.blocks.size(), 0.0);
#pragma omp parallel for schedule(dynamic) num_threads(in.threads)
  for (std::ptrdiff_t bi = 0; bi < block_count; ++bi) {
    const auto ub = static_cast<std::size_t>(bi);
    const ResidualBlock& b = in.blocks[ub];
    const Evaluated& e = evaluated[ub];
    const Eigen::Index width = e.jacobian.cols();
    Eigen::MatrixXd c_block(width, p);
    for (Eigen::Index local = 0; local < width; ++local)
      c_block.row(local) = c_theta.row(global(b, static_cast<int>(local)));
    const Eigen::Index rows = b.data_rows;
    const Eigen::MatrixXd influence =
        e.jacobian.topRows(rows).lazyProduct(c_block);  // rows x p: h_k'
    unit[ub] = influence.transpose().lazyProduct(influence);
    squares[ub] = e.residual.head(rows).squaredNorm();
    // Blocks own distinct samples, so no two threads add to the same column.
    Eigen::MatrixXd& target = psi[static_cast<std::size_t>(b.log)];
    for (Eigen::Index row = 0; row < rows; ++row) {
      target.col(b.sample_of(static_cast<int>(row) / channels)) +=
          influence.row(row).transpose() * e.residual[row];
    }
  }
  Eigen::MatrixXd unit_sum = Eigen::MatrixXd::Zero(p, p);
  double sum_squares = 0.0;
  for (std::size_t bi = 0; bi < in.blocks.size(); ++bi) {
    unit_sum += unit[bi];
    sum_squares += squares[bi];
  }

  const std::vector<std::vector<char>> has_data = residuals.samples_with_data();
  int samples = 0;
  for (const auto& log : has_data) samples += static_cast<int>(std::count(log.begin(), log.end(), 1));
  const double lc = correlation_length(residuals, std::max(1, samples / 50));
  const int block = batch_block_length(lc, samples, in.minimum_block);
  const BatchMeans means = batch_means(psi, has_data, block, p);
  out.report.correlation_length = lc;
  out.report.block_length = block;
  out.report.blocks = means.blocks;
  if (means.blocks < 2) {
    out.report.message = "too few samples for the covariance";
    return out;
  }
  out.covariance = means.meat;
  // White residuals of variance sigma^2 (in noise scales): Cov = sigma^2 sum_k h_k h_k'.
  const double dof = std::max(1, residuals.present_count() - in.free_parameters);
  out.covariance_white = unit_sum * (sum_squares / dof);
  set_covariance(out.report, out.covariance, means.blocks, in.confidence);
  return out;
}

}  // namespace feedtune
