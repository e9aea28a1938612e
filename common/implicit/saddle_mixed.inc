// File: saddle_mixed.inc
//
// The bodies of the double Cholesky solve and the mixed-precision RBF saddle solve
// (cholesky_avx2.h), included by cholesky_avx2.cc (AVX2 + FMA build: CholeskySolveAvx2,
// SaddleSolveMixedAvx2, SaddleSolveMixedOpAvx2) and cholesky_avx512.cc (AVX-512 build:
// the same names ending in Avx512), each with Eigen under its own namespace name (LB_EIGEN_NS) so
// that no template instance is shared between the builds. Not a header: include it only
// there, inside namespace lightbone::implicit, after <cmath> and Eigen's Cholesky, Core
// and LU modules.
bool LB_CHOLESKY_FN(double* a, long n, double* b, long k) {
  namespace E = LB_EIGEN_NS;
  E::Map<E::MatrixXd> A(a, n, n);
  E::Map<E::MatrixXd> B(b, n, k);
  E::LLT<E::Ref<E::MatrixXd>, E::Lower> llt(A);
  if (llt.info() != E::Success) return false;
  llt.solveInPlace(B);
  return true;
}

bool LB_SADDLE_OP_FN(SubtractProductFn subtract_product, const void* context, long n,
                     const double* p, const double* h, float* work, double* d, double* s,
                     MixedSolveReport* report) {
  namespace E = LB_EIGEN_NS;
  MixedSolveReport local;
  MixedSolveReport& rep = report != nullptr ? *report : local;
  rep = MixedSolveReport();
  constexpr double kTarget = 1e-11;
  constexpr double kAccept = 1e-9;
  constexpr int kMaxSteps = 12;
  if (n < 1) return false;
  const E::Map<const E::MatrixXd> P(p, n, 4);
  const E::Map<const E::VectorXd> H(h, n);
  E::Map<E::MatrixXf> F(work, n, n);
  E::LLT<E::Ref<E::MatrixXf>, E::Lower> llt(F);
  if (llt.info() != E::Success) return false;
  rep.float_factor = true;
  // Y = F^-1 P (float), the Schur complement S = P^T Y and its inverse (double, 4 x 4);
  // F^-1 h for the first step in the same pass over the factor (a fifth column).
  E::MatrixXf yf(n, 5);
  yf.leftCols<4>() = P.cast<float>();
  yf.col(4) = H.cast<float>();
  llt.solveInPlace(yf);
  const E::MatrixXd Y = yf.leftCols<4>().cast<double>();
  const E::Matrix4d S = P.transpose() * Y;
  const E::FullPivLU<E::Matrix4d> schur(S);
  if (!schur.isInvertible()) return false;
  // M^-1 [r1; r2]: u = F^-1 r1, t = S^-1 (P^T u - r2), e = u - Y t.
  E::VectorXf uf(n);
  E::VectorXd e(n);
  E::Vector4d t;
  auto apply = [&](const E::VectorXd& r1, const E::Vector4d& r2) {
    uf = r1.cast<float>();
    llt.solveInPlace(uf);
    e = uf.cast<double>();
    t = schur.solve(P.transpose() * e - r2);
    e.noalias() -= Y * t;
  };
  E::VectorXd x(n), r1(n);
  E::Vector4d sp;
  // apply(H, 0), its float solve done above.
  e = yf.col(4).cast<double>();
  t = schur.solve(P.transpose() * e);
  e.noalias() -= Y * t;
  x = e;
  sp = t;
  double prev = HUGE_VAL;
  bool accepted = false;
  for (int step = 0; step < kMaxSteps; ++step) {
    r1 = H;
    subtract_product(context, x.data(), r1.data());
    r1.noalias() -= P * sp;
    const E::Vector4d r2 = -(P.transpose() * x);
    apply(r1, r2);
    const double xn = x.norm(), sn = sp.norm();
    const double rel = std::fmax(xn > 0 ? e.norm() / xn : e.norm() > 0 ? HUGE_VAL : 0.0,
                                 sn > 0 ? t.norm() / sn : t.norm() > 0 ? HUGE_VAL : 0.0);
    if (!std::isfinite(rel)) break;
    if (rel > 0.5 * prev) {
      // At the residual's rounding floor (or diverging): keep x if it is close enough.
      accepted = rel <= kAccept;
      rep.last_correction = rel;
      break;
    }
    x += e;
    sp += t;
    rep.refinements = step + 1;
    rep.last_correction = rel;
    // Estimated error after this step: the correction times its contraction.
    if (prev < HUGE_VAL && rel * (rel / prev) <= kTarget) {
      accepted = true;
      break;
    }
    if (rel == 0) {
      accepted = true;
      break;
    }
    prev = rel;
  }
  if (!accepted || !x.allFinite() || !sp.allFinite()) return false;
  rep.converged = true;
  E::Map<E::VectorXd>{d, n} = x;
  E::Map<E::Vector4d>{s} = sp;
  return true;
}

namespace {

// The stored matrix of LB_SADDLE_FN: r -= A x with Eigen's symmetric product.
struct LB_SADDLE_STORED {
  const double* a;
  long n;
  static void SubtractProduct(const void* context, const double* x, double* r) {
    namespace E = LB_EIGEN_NS;
    const auto* m = static_cast<const LB_SADDLE_STORED*>(context);
    const E::Map<const E::MatrixXd> A(m->a, m->n, m->n);
    E::Map<E::VectorXd> R(r, m->n);
    R.noalias() -= A.selfadjointView<E::Lower>() * E::Map<const E::VectorXd>(x, m->n);
  }
};

}  // namespace

bool LB_SADDLE_FN(const double* a, long n, const double* p, const double* h, float* work,
                  double* d, double* s, MixedSolveReport* report) {
  namespace E = LB_EIGEN_NS;
  if (n < 1) {
    if (report != nullptr) *report = MixedSolveReport();
    return false;
  }
  const E::Map<const E::MatrixXd> A(a, n, n);
  E::Map<E::MatrixXf> F(work, n, n);
  for (long j = 0; j < n; ++j) F.col(j).tail(n - j) = A.col(j).tail(n - j).cast<float>();
  const LB_SADDLE_STORED stored{a, n};
  return LB_SADDLE_OP_FN(&LB_SADDLE_STORED::SubtractProduct, &stored, n, p, h, work, d, s,
                         report);
}
