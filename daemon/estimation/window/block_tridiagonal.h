// Block-tridiagonal Cholesky: solves H x = b for a symmetric positive definite H made of n blocks
// S x S on the diagonal (diag[k] = H_kk) and below it (lower[k] = H_{k+1,k}), as the normal matrix
// of a chain of states linked by a motion model is. H = L L^T with L block lower bidiagonal
// (diagonal blocks chol(D_k), sub-diagonal B_k = H_{k,k-1} L_{k-1}^-T); O(n S^3), never an (nS)^2
// matrix. The last D_{n-1} = L_{n-1} L_{n-1}^T is the marginal information of the last state
// (the Schur complement of all the others), whose inverse is that state's covariance.
// Fixed capacity N blocks, no heap; the object is scratch (large: keep it off the stack).
// Thread-safety: none.
#pragma once

#include <array>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace uwb {

template <int S, int N>
class BlockTridiagonalCholesky {
 public:
  using Block = Eigen::Matrix<double, S, S>;
  using Vec = Eigen::Matrix<double, S, 1>;

  // Factorises the first n blocks. `diag` has n entries, `lower` n - 1. Returns false when a pivot
  // block is not positive definite (then nothing is valid).
  bool Factor(const Block* diag, const Block* lower, int n) {
    n_ = n;
    for (int k = 0; k < n; ++k) {
      Block d = diag[k];
      if (k > 0) {
        // B_k = H_{k,k-1} L_{k-1}^-T  <=>  B_k^T = L_{k-1}^-1 H_{k,k-1}^T
        b_[k] = llt_[k - 1].matrixL().solve(lower[k - 1].transpose()).transpose();
        d.noalias() -= b_[k] * b_[k].transpose();
      }
      llt_[k].compute(d);
      if (llt_[k].info() != Eigen::Success) return false;
    }
    return true;
  }

  // Solves H x = b in place (`x` holds b on entry). REQUIRES: a successful Factor().
  void Solve(Vec* x) const {
    for (int k = 0; k < n_; ++k) {
      if (k > 0) x[k].noalias() -= b_[k] * x[k - 1];
      llt_[k].matrixL().solveInPlace(x[k]);
    }
    for (int k = n_ - 1; k >= 0; --k) {
      if (k + 1 < n_) x[k].noalias() -= b_[k + 1].transpose() * x[k + 1];
      llt_[k].matrixU().solveInPlace(x[k]);
    }
  }

  // Covariance of the last state: (L_{n-1} L_{n-1}^T)^-1.
  Block LastCovariance() const { return llt_[n_ - 1].solve(Block::Identity()); }
  // Marginal information of the last state.
  Block LastInformation() const { return llt_[n_ - 1].reconstructedMatrix(); }

 private:
  std::array<Eigen::LLT<Block>, N> llt_;
  std::array<Block, N> b_;
  int n_ = 0;
};

}  // namespace uwb
