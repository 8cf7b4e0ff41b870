#pragma once
// Single-precision matrix products on row-major memory through the Fortran BLAS that libtorch
// itself calls (OpenBLAS through Debian's alternatives), for the kernels that run their own
// loops (models::attend, models::fused). Internal to itorl_models: no torch here.

#include <cstddef>
#include <cstdint>

// The two trailing arguments are gfortran's hidden lengths of the character arguments.
extern "C" void sgemm_(const char* transa, const char* transb, const int* m, const int* n,
                       const int* k, const float* alpha, const float* a, const int* lda,
                       const float* b, const int* ldb, const float* beta, float* c, const int* ldc,
                       size_t, size_t);

namespace itorl::models::blas {

/// C (M×N) = alpha · op(A) op(B) + beta · C, all row-major with row strides lda, ldb, ldc: the
/// column-major BLAS computes Cᵀ = op(B)ᵀ op(A)ᵀ on the same memory. beta 0 ignores C's contents.
inline void gemm(bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, float alpha,
                 const float* A, int64_t lda, const float* B, int64_t ldb, float beta, float* C,
                 int64_t ldc) {
  if (M == 0 || N == 0) return;
  const char ta = trans_b ? 'T' : 'N', tb = trans_a ? 'T' : 'N';
  const int m = static_cast<int>(N), n = static_cast<int>(M), k = static_cast<int>(K);
  const int la = static_cast<int>(ldb), lb = static_cast<int>(lda), lc = static_cast<int>(ldc);
  sgemm_(&ta, &tb, &m, &n, &k, &alpha, B, &la, A, &lb, &beta, C, &lc, 1, 1);
}

}  // namespace itorl::models::blas
