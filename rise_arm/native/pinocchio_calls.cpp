// Pinocchio's aba and joint-torque regressor as C functions of raw pointers, for compiled loops.
//
// The model and data are the very objects of the Python session (their addresses come from
// rise_model_address and rise_data_address), and both algorithms are the instantiations in
// libpinocchio_default that the Python bindings call: the same arithmetic, bit for bit, without
// a Python call around each.
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <boost/python/extract.hpp>
#include <limits>

using pinocchio::Data;
using pinocchio::Model;
using Vector = Eigen::Ref<const Eigen::VectorXd>;
using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The joint-torque regressor as libpinocchio_default holds it, instantiated on VectorXd for the
// Python bindings: declared, not included, so that this file compiles in seconds and calls that
// very instance.
namespace pinocchio {
template <typename Scalar, int Options, template <typename, int> class JointCollectionTpl, typename ConfigVectorType,
          typename TangentVectorType1, typename TangentVectorType2>
typename DataTpl<Scalar, Options, JointCollectionTpl>::MatrixXs& computeJointTorqueRegressor(
    const ModelTpl<Scalar, Options, JointCollectionTpl>& model, DataTpl<Scalar, Options, JointCollectionTpl>& data,
    const Eigen::MatrixBase<ConfigVectorType>& q, const Eigen::MatrixBase<TangentVectorType1>& v,
    const Eigen::MatrixBase<TangentVectorType2>& a);
}

extern "C" {

// The address of the pin.Model held by a Python object, or null if it holds none.
void* rise_model_address(PyObject* object) {
  boost::python::extract<Model&> held(object);
  return held.check() ? static_cast<void*>(&held()) : nullptr;
}

// The address of the pin.Data held by a Python object, or null if it holds none.
void* rise_data_address(PyObject* object) {
  boost::python::extract<Data&> held(object);
  return held.check() ? static_cast<void*>(&held()) : nullptr;
}

// a = aba(model, data, q, v, tau), each of nq or nv doubles; NaN where Pinocchio throws, which a
// loop's divergence check then stops at.
void rise_aba(const void* model, void* data, const double* q, const double* v, const double* tau, double* a) noexcept {
  const Model& m = *static_cast<const Model*>(model);
  Data& d = *static_cast<Data*>(data);
  Eigen::Map<Eigen::VectorXd> out(a, m.nv);
  try {
    Eigen::Map<const Eigen::VectorXd> q_(q, m.nq), v_(v, m.nv), tau_(tau, m.nv);
    pinocchio::aba(m, d, Vector(q_), Vector(v_), Vector(tau_));
    out = d.ddq;
  } catch (...) {
    out.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
}

// The joint-torque regressor at (q, v, a), written row-major, (nv, 10 (njoints - 1)); NaN where
// Pinocchio throws.
void rise_regressor(const void* model, void* data, const double* q, const double* v, const double* a,
                    double* out) noexcept {
  const Model& m = *static_cast<const Model*>(model);
  Data& d = *static_cast<Data*>(data);
  Eigen::Map<RowMajor> Y_out(out, m.nv, 10 * (m.njoints - 1));
  try {
    thread_local Eigen::VectorXd q_, v_, a_;
    q_ = Eigen::Map<const Eigen::VectorXd>(q, m.nq);
    v_ = Eigen::Map<const Eigen::VectorXd>(v, m.nv);
    a_ = Eigen::Map<const Eigen::VectorXd>(a, m.nv);
    Y_out = pinocchio::computeJointTorqueRegressor(m, d, q_, v_, a_);
  } catch (...) {
    Y_out.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
}

// M = crba(model, data, q) (the local convention, the bindings' default), written row-major, (nv, nv),
// its lower triangle mirrored from the upper as the bindings return it; the two unused arguments keep
// the entry points' shape. NaN where Pinocchio throws.
void rise_crba(const void* model, void* data, const double* q, const double*, const double*, double* out) noexcept {
  const Model& m = *static_cast<const Model*>(model);
  Data& d = *static_cast<Data*>(data);
  Eigen::Map<RowMajor> M_out(out, m.nv, m.nv);
  try {
    Eigen::Map<const Eigen::VectorXd> q_(q, m.nq);
    pinocchio::crba(m, d, Vector(q_), pinocchio::Convention::LOCAL);
    d.M.triangularView<Eigen::StrictlyLower>() = d.M.transpose().triangularView<Eigen::StrictlyLower>();
    M_out = d.M;
  } catch (...) {
    M_out.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
}
}
