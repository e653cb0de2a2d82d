#pragma once
// Variable-step, error-controlled integration of a DynamicModel with SUNDIALS
// CVODE (6.4, SUNContext API): the simulated plant of the closed-loop examples
// and the accuracy reference for Rk4. Needs the CMake target cotrack::sundials.
//
// integrate(x, u, dt) solves ẋ = f(x, u) over [0, dt] with u held, to the
// caller's tolerances (per component |err_i| ≲ rtol |x_i| + atol). Method: BDF
// (variable order 1-5, the default; robust if a user's model is stiff) or
// Adams-Moulton (order 1-12, fewer steps for smooth non-stiff models like the
// multirotor at tight tolerances), both with Newton iterations on a dense
// direct linear solver whose Jacobian is exact: the model's linearize() if
// AnalyticallyLinearizable, forward-mode AD otherwise.
//
// The CVODE memory, the solution vector, the dense matrix and the linear
// solver are allocated once, in the constructor; each call re-initialises
// CVODE (CVodeReInit, no allocation) because the held input makes the
// right-hand side jump between calls, so no step-size history may carry over.
// Every CVODE return value is checked: setup failures throw, integration
// failures come back as a CvodeStatus and leave x unchanged.
//
// Quaternions: like Rk4, the plant integrates the model as written and does
// not renormalise; a simulator renormalises the attitude after each call.

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "cotrack/integrate/rk4.hpp"
#include "cotrack/model/concepts.hpp"

namespace cotrack {

/// Outcome of CvodePlant::integrate. Anything but kOk left x unchanged.
enum class CvodeStatus {
  kOk,
  kInvalidInput,        ///< x or u not finite, or dt negative or not finite
  kTooMuchWork,         ///< max_steps internal steps did not reach dt (CV_TOO_MUCH_WORK)
  kTooMuchAccuracy,     ///< tolerances below machine precision for this solution (CV_TOO_MUCH_ACC)
  kErrorTestFailure,    ///< repeated local error test failures, or step size underflow (CV_ERR_FAILURE)
  kConvergenceFailure,  ///< repeated Newton convergence failures (CV_CONV_FAILURE)
  kLinearSolverFailure, ///< dense setup/solve failed (CV_LSETUP_FAIL, CV_LSOLVE_FAIL)
  kRhsFailure,          ///< f(x, u) was not finite where CVODE needed it (CV_*RHSFUNC*)
  kNonFiniteResult,     ///< CVODE returned success but the state is not finite
  kOtherFailure,        ///< any other CVODE error; see last_error_message()
};

/// Human-readable name of a CvodeStatus.
constexpr const char* to_string(CvodeStatus s) {
  switch (s) {
    case CvodeStatus::kOk: return "ok";
    case CvodeStatus::kInvalidInput: return "invalid input (x or u not finite, or dt negative or not finite)";
    case CvodeStatus::kTooMuchWork: return "too much work (max_steps reached before dt)";
    case CvodeStatus::kTooMuchAccuracy: return "too much accuracy requested";
    case CvodeStatus::kErrorTestFailure: return "repeated error test failures";
    case CvodeStatus::kConvergenceFailure: return "repeated nonlinear convergence failures";
    case CvodeStatus::kLinearSolverFailure: return "linear solver failure";
    case CvodeStatus::kRhsFailure: return "right-hand side not finite";
    case CvodeStatus::kNonFiniteResult: return "non-finite result";
    case CvodeStatus::kOtherFailure: return "CVODE failure";
  }
  return "unknown";
}

/// Linear multistep family used by CVODE.
enum class CvodeMethod { kBdf, kAdams };

/// CvodePlant settings, validated by the constructor.
struct CvodeSettings {
  double rtol = 1e-8;                       ///< relative tolerance, > 0
  double atol = 1e-10;                      ///< absolute tolerance (all components), > 0
  CvodeMethod method = CvodeMethod::kBdf;   ///< BDF (default) or Adams
  long max_steps = 100000;                  ///< internal steps allowed per integrate(), > 0
};

/// The model integrated by CVODE over intervals with the input held.
template <DynamicModel M>
class CvodePlant {
 public:
  static constexpr int nx = M::nx;
  static constexpr int nu = M::nu;

  /// BDF with the given tolerances; throws std::invalid_argument for bad
  /// tolerances, std::runtime_error if SUNDIALS cannot be set up.
  CvodePlant(M model, double rtol, double atol) : CvodePlant(std::move(model), CvodeSettings{rtol, atol}) {}

  /// Full settings; same exceptions.
  CvodePlant(M model, const CvodeSettings& settings) : data_(std::make_unique<Data>(std::move(model))) {
    if (!(settings.rtol > 0) || !std::isfinite(settings.rtol) || !(settings.atol > 0) || !std::isfinite(settings.atol))
      throw std::invalid_argument("cotrack::CvodePlant: rtol and atol must be finite and > 0");
    if (settings.max_steps <= 0) throw std::invalid_argument("cotrack::CvodePlant: max_steps must be > 0");
    try {
      setup(settings);
    } catch (...) {
      release();
      throw;
    }
  }

  CvodePlant(const CvodePlant&) = delete;
  CvodePlant& operator=(const CvodePlant&) = delete;
  CvodePlant(CvodePlant&& o) noexcept { take(o); }
  CvodePlant& operator=(CvodePlant&& o) noexcept {
    if (this != &o) {
      release();
      take(o);
    }
    return *this;
  }
  ~CvodePlant() { release(); }

  /// The integrated model; its parameters may be changed between calls.
  M& model() { return data_->model; }
  const M& model() const { return data_->model; }

  /// x ← x(dt) for ẋ = f(x, u) with u held over [0, dt]. dt = 0 returns kOk
  /// with x unchanged. On any failure x is left unchanged.
  CvodeStatus integrate(Vec<double, nx>& x, const Vec<double, nu>& u, double dt) noexcept {
    if (!x.allFinite() || !u.allFinite() || !std::isfinite(dt) || dt < 0) return CvodeStatus::kInvalidInput;
    last_steps_ = 0;
    if (dt == 0) return CvodeStatus::kOk;
    data_->u = u;
    data_->message[0] = '\0';
    Eigen::Map<Vec<double, nx>> y(N_VGetArrayPointer(y_));
    y = x;
    int flag = CVodeReInit(mem_, 0.0, y_);
    if (flag == CV_SUCCESS) flag = CVodeSetStopTime(mem_, dt);
    sunrealtype t = 0;
    if (flag == CV_SUCCESS) flag = CVode(mem_, dt, y_, &t, CV_NORMAL);
    long steps = 0;
    if (CVodeGetNumSteps(mem_, &steps) == CV_SUCCESS) last_steps_ = steps;
    if (flag < 0) return status_of(flag);
    if (!y.allFinite()) return CvodeStatus::kNonFiniteResult;
    x = y;
    return CvodeStatus::kOk;
  }

  /// Internal CVODE steps taken by the last integrate() call.
  long last_steps() const { return last_steps_; }

  /// Message of the last error CVODE reported during integrate(), or "".
  const char* last_error_message() const { return data_->message; }

 private:
  // Stable across moves (CVODE keeps a pointer to it as user data).
  struct Data {
    explicit Data(M m) : model(std::move(m)), u(Vec<double, nu>::Zero()) {}
    M model;
    Vec<double, nu> u;
    char message[256] = {};
  };

  void setup(const CvodeSettings& s) {
    auto check = [](bool ok, const char* what) {
      if (!ok) throw std::runtime_error(std::string("cotrack::CvodePlant: ") + what + " failed");
    };
    check(SUNContext_Create(nullptr, &ctx_) == 0, "SUNContext_Create");
    y_ = N_VNew_Serial(nx, ctx_);
    check(y_ != nullptr, "N_VNew_Serial");
    N_VConst(0.0, y_);
    mem_ = CVodeCreate(s.method == CvodeMethod::kBdf ? CV_BDF : CV_ADAMS, ctx_);
    check(mem_ != nullptr, "CVodeCreate");
    check(CVodeSetErrHandlerFn(mem_, &CvodePlant::error_handler, data_.get()) == CV_SUCCESS, "CVodeSetErrHandlerFn");
    check(CVodeInit(mem_, &CvodePlant::rhs, 0.0, y_) == CV_SUCCESS, "CVodeInit");
    check(CVodeSStolerances(mem_, s.rtol, s.atol) == CV_SUCCESS, "CVodeSStolerances");
    check(CVodeSetUserData(mem_, data_.get()) == CV_SUCCESS, "CVodeSetUserData");
    check(CVodeSetMaxNumSteps(mem_, s.max_steps) == CV_SUCCESS, "CVodeSetMaxNumSteps");
    J_ = SUNDenseMatrix(nx, nx, ctx_);
    check(J_ != nullptr, "SUNDenseMatrix");
    ls_ = SUNLinSol_Dense(y_, J_, ctx_);
    check(ls_ != nullptr, "SUNLinSol_Dense");
    check(CVodeSetLinearSolver(mem_, ls_, J_) == CV_SUCCESS, "CVodeSetLinearSolver");
    check(CVodeSetJacFn(mem_, &CvodePlant::jacobian) == CV_SUCCESS, "CVodeSetJacFn");
  }

  void release() noexcept {
    if (mem_) CVodeFree(&mem_);
    if (ls_) SUNLinSolFree(ls_);
    if (J_) SUNMatDestroy(J_);
    if (y_) N_VDestroy(y_);
    if (ctx_) SUNContext_Free(&ctx_);
    mem_ = nullptr;
    ls_ = nullptr;
    J_ = nullptr;
    y_ = nullptr;
    ctx_ = nullptr;
  }

  void take(CvodePlant& o) noexcept {
    data_ = std::move(o.data_);
    ctx_ = std::exchange(o.ctx_, nullptr);
    y_ = std::exchange(o.y_, nullptr);
    J_ = std::exchange(o.J_, nullptr);
    ls_ = std::exchange(o.ls_, nullptr);
    mem_ = std::exchange(o.mem_, nullptr);
    last_steps_ = o.last_steps_;
  }

  static CvodeStatus status_of(int flag) {
    switch (flag) {
      case CV_TOO_MUCH_WORK: return CvodeStatus::kTooMuchWork;
      case CV_TOO_MUCH_ACC: return CvodeStatus::kTooMuchAccuracy;
      case CV_ERR_FAILURE: return CvodeStatus::kErrorTestFailure;
      case CV_CONV_FAILURE: return CvodeStatus::kConvergenceFailure;
      case CV_LINIT_FAIL:
      case CV_LSETUP_FAIL:
      case CV_LSOLVE_FAIL: return CvodeStatus::kLinearSolverFailure;
      case CV_RHSFUNC_FAIL:
      case CV_FIRST_RHSFUNC_ERR:
      case CV_REPTD_RHSFUNC_ERR:
      case CV_UNREC_RHSFUNC_ERR: return CvodeStatus::kRhsFailure;
      default: return CvodeStatus::kOtherFailure;
    }
  }

  // ẏ = f(y, u). A non-finite value is a recoverable failure (return 1): CVODE
  // retries with a smaller step, and reports CV_*RHSFUNC_ERR if that fails too.
  static int rhs(sunrealtype, N_Vector y, N_Vector ydot, void* user) {
    const Data& d = *static_cast<const Data*>(user);
    const Eigen::Map<const Vec<double, nx>> x(N_VGetArrayPointer(y));
    Eigen::Map<Vec<double, nx>> f(N_VGetArrayPointer(ydot));
    f = d.model.template dynamics<double>(Vec<double, nx>(x), d.u);
    return f.allFinite() ? 0 : 1;
  }

  // Exact Jacobian ∂f/∂y into CVODE's column-major dense matrix.
  static int jacobian(sunrealtype, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
    const Data& d = *static_cast<const Data*>(user);
    const Eigen::Map<const Vec<double, nx>> x(N_VGetArrayPointer(y));
    const Linearization<nx, nu> lin = linearize_model(d.model, Vec<double, nx>(x), d.u);
    if (!lin.A.allFinite()) return 1;
    Eigen::Map<Mat<double, nx, nx>>(SUNDenseMatrix_Data(J)) = lin.A;
    return 0;
  }

  static void error_handler(int, const char*, const char* function, char* msg, void* user) {
    Data& d = *static_cast<Data*>(user);
    std::snprintf(d.message, sizeof(d.message), "%s: %s", function ? function : "", msg ? msg : "");
  }

  std::unique_ptr<Data> data_;
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  SUNMatrix J_ = nullptr;
  SUNLinearSolver ls_ = nullptr;
  void* mem_ = nullptr;
  long last_steps_ = 0;
};

}  // namespace cotrack
