#include "solver/preconditioner.hpp"

#include <stdexcept>
#include <string>

#ifdef PERIDYN_HAVE_CHOLMOD
// OpenBLAS's own thread count (the BLAS under CHOLMOD's supernodes); absent
// from other BLAS builds, hence weak.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));
#endif

namespace peridyn::detail {

Solver::Preconditioner resolved(Solver::Preconditioner p) {
#ifdef PERIDYN_HAVE_CHOLMOD
    constexpr bool have_cholmod = true;
#else
    constexpr bool have_cholmod = false;
#endif
    if (p != Solver::Preconditioner::automatic) return p;
    return have_cholmod ? Solver::Preconditioner::supernodal_cholesky
                        : Solver::Preconditioner::jacobi;
}

#ifdef PERIDYN_HAVE_CHOLMOD
namespace {

void blas_threads(int n) {
    if (openblas_set_num_threads) openblas_set_num_threads(n);
}

cholmod_sparse view(SpMat& K) {
    cholmod_sparse A{};
    A.nrow = A.ncol = static_cast<std::size_t>(K.rows());
    A.nzmax = static_cast<std::size_t>(K.nonZeros());
    A.p = K.outerIndexPtr();
    A.i = K.innerIndexPtr();
    A.x = K.valuePtr();
    A.stype = -1;
    A.itype = CHOLMOD_INT;
    A.xtype = CHOLMOD_REAL;
    A.dtype = CHOLMOD_DOUBLE;
    A.sorted = 1;
    A.packed = 1;
    return A;
}

}  // namespace

SupernodalCholesky::SupernodalCholesky(int threads) {
    cholmod_start(&cm_);
    cm_.supernodal = CHOLMOD_SUPERNODAL;
    cm_.print = 0;
    threads_ = threads;
    blas_threads(1);
}

SupernodalCholesky::~SupernodalCholesky() {
    release();
    cholmod_finish(&cm_);
}

void SupernodalCholesky::release() {
    if (L_) cholmod_free_factor(&L_, &cm_);
    L_ = nullptr;
}

bool SupernodalCholesky::factorize(SpMat& K) {
    cholmod_sparse A = view(K);
    if (!L_) {
        L_ = cholmod_analyze(&A, &cm_);
        if (!L_)
            throw std::runtime_error("CHOLMOD could not analyse the tangent (status " +
                                     std::to_string(cm_.status) + ")");
    }
    blas_threads(threads_);
    cholmod_factorize(&A, L_, &cm_);
    blas_threads(1);
    return cm_.status == CHOLMOD_OK && L_->minor == L_->n;
}

Vec SupernodalCholesky::solve(const Vec& b) const {
    cholmod_dense B{};
    B.nrow = B.d = static_cast<std::size_t>(b.size());
    B.ncol = 1;
    B.nzmax = B.nrow;
    B.x = const_cast<double*>(b.data());
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    cholmod_dense* X = cholmod_solve(CHOLMOD_A, L_, &B, &cm_);
    if (!X) throw std::runtime_error("CHOLMOD's triangular solve failed");
    Vec x = Eigen::Map<const Vec>(static_cast<const double*>(X->x), b.size());
    cholmod_free_dense(&X, &cm_);
    return x;
}
#endif

}  // namespace peridyn::detail
