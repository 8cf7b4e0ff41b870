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
extern "C" void sgemv_(const char* trans, const int* m, const int* n, const float* alpha,
                       const float* a, const int* lda, const float* x, const int* incx,
                       const float* beta, float* y, const int* incy, size_t);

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

/// y (out) = alpha · W x for W (out × in) row-major and dense: one row through a layer without
/// gemm's packing of W (OpenBLAS 0.3.21 packs even for one row).
inline void matvec(int64_t out, int64_t in, float alpha, const float* W, const float* x, float* y) {
  if (out == 0) return;
  if (in == 0) {  // BLAS refuses a leading dimension of 0
    for (int64_t i = 0; i < out; ++i) y[i] = 0.0f;
    return;
  }
  // Row-major W (out × in) is column-major Wᵀ (in × out): y = (Wᵀ)ᵀ x.
  const char t = 'T';
  const int m = static_cast<int>(in), n = static_cast<int>(out), one = 1;
  const float zero = 0.0f;
  sgemv_(&t, &m, &n, &alpha, W, &m, x, &one, &zero, y, &one, 1);
}

}  // namespace itorl::models::blas
