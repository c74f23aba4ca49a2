// ollie_mb._pinocchio_casadi: Pinocchio's algorithms traced over casadi::SX.
//
// PyPI's `pin` wheel ships no `pinocchio.casadi` Python module, but it ships
// Pinocchio's headers, including pinocchio/autodiff/casadi.hpp.  This module
// parses a URDF with Pinocchio (double), casts the model to ModelTpl<SX>, runs
// the algorithms symbolically and hands back casadi::Function objects in
// casadi's own serialization, which Python turns back into functions with
// casadi.Function.deserialize.
//
// Python interface (CPython limited API, abi3):
//   build(urdf_xml: str, floating_base: bool, frames: Sequence[str], design: str = "") -> dict[str, str]
//     "M"      (q)       -> nv x nv joint-space inertia, symmetrized
//     "b"      (q, v)    -> nv, nonlinear effects (Coriolis/centrifugal + gravity)
//     "rnea"   (q, v, a) -> nv, inverse dynamics
//     "p:"+f   (q)       -> 3, world position of frame f
//     "R:"+f   (q)       -> 3x3, world rotation of frame f
//     "J:"+f   (q)       -> 6 x nv, frame Jacobian, LOCAL_WORLD_ALIGNED, linear rows first
//     "a:"+f   (q, v)    -> 6, classical acceleration of f at zero joint
//                           acceleration (Jdot v), LOCAL_WORLD_ALIGNED, linear first
//   design (optional): a serialized casadi Function of one input p (np x 1, the
//     design vector) with three outputs, the model's quantities as functions of p:
//       joints   12 x njoints: per joint i, the placement in its parent
//                (translation; then rotation, column-major)
//       inertias 10 x njoints: per joint i, the body's dynamic parameters
//                (Pinocchio's order: m, m c, I about the joint frame xx xy yy xz yz zz)
//       frames   12 x nframes: per frame f, model.frames[f].placement
//     Every column that is not constant is set into the SX-cast model (constant
//     columns keep the parsed values), and every function then takes p as its
//     last input (named "design"): M (q, p), b (q, v, p), rnea (q, v, a, p), p:f (q, p), R:f (q, p),
//     J:f (q, p), a:f (q, v, p).
//   casadi_version, pinocchio_version: versions built against (str)
//   casadi_runtime_version(): version reported by the libcasadi loaded now
//
// Errors: unknown frame -> KeyError (message names the frame); URDF that does
// not parse, or a design function of the wrong shape -> ValueError; anything else ->
// RuntimeError.  No C++ exception crosses into Python.

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <pinocchio/autodiff/casadi.hpp>  // must precede the other Pinocchio headers

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/config.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <casadi/casadi.hpp>
#include <casadi/config.h>
#include <casadi/core/casadi_meta.hpp>

#ifdef OLLIE_WITH_CONSOLE_BRIDGE
#include <console_bridge/console.h>
#endif

#include <cctype>
#include <cstring>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#ifndef OLLIE_BUILT_CASADI_VERSION
#error "OLLIE_BUILT_CASADI_VERSION must be set by CMake"
#endif
#ifndef OLLIE_BUILT_PINOCCHIO_VERSION
#error "OLLIE_BUILT_PINOCCHIO_VERSION must be set by CMake"
#endif

namespace {

constexpr bool same_string(const char *a, const char *b) {
  return *a == *b && (*a == '\0' || same_string(a + 1, b + 1));
}
static_assert(same_string(OLLIE_BUILT_CASADI_VERSION, CASADI_VERSION_STRING),
              "casadi CMake config and casadi headers disagree on the version");
static_assert(same_string(OLLIE_BUILT_PINOCCHIO_VERSION, PINOCCHIO_VERSION),
              "Pinocchio CMake config and Pinocchio headers disagree on the version");

using SX = casadi::SX;
using ModelD = pinocchio::ModelTpl<double>;
using ModelS = pinocchio::ModelTpl<SX>;
using DataS = pinocchio::DataTpl<SX>;
using VectorS = ModelS::VectorXs;
using Matrix6xS = DataS::Matrix6x;

struct FrameNotFound : std::runtime_error {
  explicit FrameNotFound(const std::string &what) : std::runtime_error(what) {}
};
struct UrdfError : std::runtime_error {
  explicit UrdfError(const std::string &what) : std::runtime_error(what) {}
};

// Dense SX matrix from an Eigen matrix of SX scalars.
template <typename Derived> SX to_sx(const Eigen::MatrixBase<Derived> &m) {
  SX out;
  pinocchio::casadi::copy(m, out);
  return SX::densify(out);
}

// A casadi Function name (letter first, then letters, digits and
// non-consecutive underscores) built from a kind and a frame name.
std::string function_name(const std::string &kind, const std::string &frame) {
  std::string out;
  for (char c : kind + "_" + frame) {
    const char d = std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
    if (d == '_' && !out.empty() && out.back() == '_') continue;
    out.push_back(d);
  }
  return out;
}

#ifdef OLLIE_WITH_CONSOLE_BRIDGE
// urdfdom reports parse errors through console_bridge (to stderr by default):
// collect them while parsing, to put them in the exception message instead.
struct Capture : console_bridge::OutputHandler {
  std::string text;
  void log(const std::string &msg, console_bridge::LogLevel level, const char *, int) override {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_WARN) return;
    if (!text.empty()) text += "; ";
    text += msg;
  }
};
#endif

ModelD parse_urdf(const std::string &urdf_xml, bool floating_base) {
  ModelD model;
  std::string details;
  bool failed = false;
  std::string what;
  {
#ifdef OLLIE_WITH_CONSOLE_BRIDGE
    static std::mutex mutex;
    static Capture capture;  // static: console_bridge may keep a pointer to it
    std::lock_guard<std::mutex> lock(mutex);
    capture.text.clear();
    console_bridge::OutputHandler *previous = console_bridge::getOutputHandler();
    console_bridge::useOutputHandler(&capture);
#endif
    try {
      if (floating_base)
        pinocchio::urdf::buildModelFromXML(urdf_xml, pinocchio::JointModelFreeFlyer(), model);
      else
        pinocchio::urdf::buildModelFromXML(urdf_xml, model);
    } catch (const std::exception &e) {
      failed = true;
      what = e.what();
    } catch (...) {
      failed = true;
      what = "unknown error";
    }
#ifdef OLLIE_WITH_CONSOLE_BRIDGE
    console_bridge::useOutputHandler(previous);
    details = capture.text;
#endif
  }
  if (failed) {
    // Collapse urdfdom's multi-line messages.
    for (char &c : details)
      if (c == '\n' || c == '\t') c = ' ';
    throw UrdfError(details.empty() ? what : what + " (" + details + ")");
  }
  return model;
}

using Serialized = std::vector<std::pair<std::string, std::string>>;

struct DesignError : std::runtime_error {
  explicit DesignError(const std::string &what) : std::runtime_error(what) {}
};

// Set the p-dependent placements and inertias of `ms` from the design function;
// returns the symbol p (empty when there is no design).
SX apply_design(ModelS &ms, const std::string &design) {
  if (design.empty()) return SX(0, 1);
  casadi::Function fn;
  try {
    fn = casadi::Function::deserialize(design);
  } catch (const std::exception &e) {
    throw DesignError(std::string("design: not a casadi Function serialization: ") + e.what());
  }
  if (fn.n_in() != 1 || fn.n_out() != 3 || fn.size2_in(0) != 1)
    throw DesignError("design: expected a Function of one column p with three outputs (joints, inertias, frames)");
  const casadi_int nj = ms.njoints, nf = static_cast<casadi_int>(ms.frames.size());
  auto check = [&](int k, casadi_int rows, casadi_int cols, const char *what) {
    if (fn.size1_out(k) != rows || fn.size2_out(k) != cols)
      throw DesignError(std::string("design: output ") + what + " is " + std::to_string(fn.size1_out(k)) + "x" +
                        std::to_string(fn.size2_out(k)) + ", the model needs " + std::to_string(rows) + "x" +
                        std::to_string(cols));
  };
  check(0, 12, nj, "joints");
  check(1, 10, nj, "inertias");
  check(2, 12, nf, "frames");
  SX p = SX::sym("p", fn.size1_in(0));
  std::vector<SX> res = fn(std::vector<SX>{p});
  for (auto &r : res) r = SX::densify(r);
  auto set_placement = [](pinocchio::SE3Tpl<SX> &M, const SX &col) {
    for (int r = 0; r < 3; ++r) M.translation()[r] = col(r);
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) M.rotation()(r, c) = col(3 + r + 3 * c);
  };
  for (casadi_int i = 1; i < nj; ++i) {
    const SX jc = res[0](casadi::Slice(), i);
    if (!jc.is_constant()) set_placement(ms.jointPlacements[i], jc);
    const SX ic = res[1](casadi::Slice(), i);
    if (!ic.is_constant()) {
      Eigen::Matrix<SX, 10, 1> dp;
      for (int r = 0; r < 10; ++r) dp[r] = ic(r);
      ms.inertias[i] = pinocchio::InertiaTpl<SX>::FromDynamicParameters(dp);
    }
  }
  for (casadi_int f = 0; f < nf; ++f) {
    const SX fc = res[2](casadi::Slice(), f);
    if (!fc.is_constant()) set_placement(ms.frames[f].placement, fc);
  }
  return p;
}

Serialized build_functions(const std::string &urdf_xml, bool floating_base,
                           const std::vector<std::string> &frames, const std::string &design) {
  const ModelD model = parse_urdf(urdf_xml, floating_base);

  std::vector<pinocchio::FrameIndex> frame_ids;
  for (const std::string &f : frames) {
    if (!model.existFrame(f)) throw FrameNotFound(f);
    frame_ids.push_back(model.getFrameId(f));
  }

  ModelS ms = model.cast<SX>();
  const SX p = apply_design(ms, design);
  const bool with_p = p.size1() > 0;
  const int nq = model.nq, nv = model.nv;

  SX q = SX::sym("q", nq), v = SX::sym("v", nv), a = SX::sym("a", nv);
  VectorS qe(nq), ve(nv), ae(nv);
  pinocchio::casadi::copy(q, qe);
  pinocchio::casadi::copy(v, ve);
  pinocchio::casadi::copy(a, ae);
  const VectorS zero = VectorS::Zero(nv);

  const casadi::Dict opts{{"cse", true}};
  Serialized out;
  auto add = [&](const std::string &key, const std::string &name, std::vector<SX> in,
                 std::vector<std::string> names_in, const SX &ex,
                 const std::string &name_out) {
    if (with_p) {  // the design vector is the last input
      in.push_back(p);
      names_in.push_back("design");
    }
    casadi::Function fun(name, in, {ex}, names_in, {name_out}, opts);
    out.emplace_back(key, fun.serialize());
  };

  // Joint-space dynamics.
  {
    DataS d(ms);
    pinocchio::crba(ms, d, qe);
    // crba fills the upper triangle only.
    for (int j = 0; j < nv; ++j)
      for (int i = j + 1; i < nv; ++i) d.M(i, j) = d.M(j, i);
    add("M", "M", {q}, {"q"}, to_sx(d.M), "M");
  }
  {
    DataS d(ms);
    pinocchio::nonLinearEffects(ms, d, qe, ve);
    add("b", "b", {q, v}, {"q", "v"}, to_sx(d.nle), "b");
  }
  {
    DataS d(ms);
    pinocchio::rnea(ms, d, qe, ve, ae);
    add("rnea", "rnea", {q, v, a}, {"q", "v", "a"}, to_sx(d.tau), "tau");
  }

  if (frames.empty()) return out;

  // Frame kinematics: placements and Jacobians depend on q only.
  DataS dq(ms);
  pinocchio::computeJointJacobians(ms, dq, qe);
  pinocchio::updateFramePlacements(ms, dq);
  // Classical acceleration at zero joint acceleration: Jdot(q, v) v.
  DataS dqv(ms);
  pinocchio::forwardKinematics(ms, dqv, qe, ve, zero);
  pinocchio::updateFramePlacements(ms, dqv);

  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::string &f = frames[k];
    const pinocchio::FrameIndex id = frame_ids[k];
    const auto &oMf = dq.oMf[id];
    add("p:" + f, function_name("p", f), {q}, {"q"}, to_sx(oMf.translation()), "p");
    add("R:" + f, function_name("R", f), {q}, {"q"}, to_sx(oMf.rotation()), "R");

    Matrix6xS J = Matrix6xS::Zero(6, nv);
    pinocchio::getFrameJacobian(ms, dq, id, pinocchio::LOCAL_WORLD_ALIGNED, J);
    add("J:" + f, function_name("J", f), {q}, {"q"}, to_sx(J), "J");

    const pinocchio::MotionTpl<SX> acc =
      pinocchio::getFrameClassicalAcceleration(ms, dqv, id, pinocchio::LOCAL_WORLD_ALIGNED);
    const Eigen::Matrix<SX, 6, 1> acc6 = acc.toVector();  // linear first
    add("a:" + f, function_name("a", f), {q, v}, {"q", "v"}, to_sx(acc6), "acc");
  }
  return out;
}

bool is_ascii(const std::string &s) {
  for (unsigned char c : s)
    if (c >= 0x80) return false;
  return true;
}

// --------------------------------------------------------------------------
// Python glue.
// --------------------------------------------------------------------------

const char *build_doc =
  "build(urdf_xml, floating_base, frames, design='') -> dict[str, str]\n\n"
  "Parse a URDF string with Pinocchio, trace its algorithms over casadi.SX and return\n"
  "casadi.Function serializations (casadi.Function.deserialize turns them back):\n"
  "'M' (q), 'b' (q, v), 'rnea' (q, v, a), and for each frame f 'p:f' (q), 'R:f' (q),\n"
  "'J:f' (q) and 'a:f' (q, v); Jacobians and accelerations LOCAL_WORLD_ALIGNED, linear\n"
  "first. KeyError for a frame the model lacks, ValueError for a URDF that does not parse.\n"
  "design: a serialized casadi Function p -> (joints 12 x njoints, inertias 10 x njoints,\n"
  "frames 12 x nframes) giving placements and dynamic parameters as functions of the design\n"
  "vector p; then every function takes p as its last input.";

PyObject *py_build(PyObject * /*self*/, PyObject *args, PyObject *kwargs) {
  static const char *kwlist[] = {"urdf_xml", "floating_base", "frames", "design", nullptr};
  const char *xml = nullptr;
  Py_ssize_t xml_len = 0;
  int floating_base = 0;
  PyObject *frames_obj = nullptr;
  const char *design_c = nullptr;
  Py_ssize_t design_len = 0;
  if (!PyArg_ParseTupleAndKeywords(args, kwargs, "s#pO|s#:build", const_cast<char **>(kwlist), &xml,
                                   &xml_len, &floating_base, &frames_obj, &design_c, &design_len))
    return nullptr;
  const std::string design = design_c ? std::string(design_c, static_cast<std::size_t>(design_len)) : std::string();
  if (PyUnicode_Check(frames_obj) || PyBytes_Check(frames_obj)) {
    PyErr_SetString(PyExc_TypeError, "frames must be a sequence of str, not a single string");
    return nullptr;
  }
  const Py_ssize_t n = PySequence_Size(frames_obj);
  if (n < 0) {
    PyErr_Clear();
    PyErr_SetString(PyExc_TypeError, "frames must be a sequence of str");
    return nullptr;
  }
  std::vector<std::string> frames;
  frames.reserve(static_cast<std::size_t>(n));
  for (Py_ssize_t i = 0; i < n; ++i) {
    PyObject *item = PySequence_GetItem(frames_obj, i);
    if (!item) return nullptr;
    if (!PyUnicode_Check(item)) {
      Py_DECREF(item);
      PyErr_SetString(PyExc_TypeError, "frames must be a sequence of str");
      return nullptr;
    }
    Py_ssize_t len = 0;
    const char *s = PyUnicode_AsUTF8AndSize(item, &len);
    if (!s) {
      Py_DECREF(item);
      return nullptr;
    }
    frames.emplace_back(s, static_cast<std::size_t>(len));
    Py_DECREF(item);
  }
  const std::string urdf(xml, static_cast<std::size_t>(xml_len));

  Serialized result;
  PyObject *exc_type = nullptr;
  std::string message;
  Py_BEGIN_ALLOW_THREADS
  try {
    result = build_functions(urdf, floating_base != 0, frames, design);
  } catch (const FrameNotFound &e) {
    exc_type = PyExc_KeyError;
    message = std::string("frame '") + e.what() + "' is not in the model";
  } catch (const DesignError &e) {
    exc_type = PyExc_ValueError;
    message = e.what();
  } catch (const UrdfError &e) {
    exc_type = PyExc_ValueError;
    message = e.what();
  } catch (const std::exception &e) {
    exc_type = PyExc_RuntimeError;
    message = std::string("Pinocchio/CasADi tracing failed: ") + e.what();
  } catch (...) {
    exc_type = PyExc_RuntimeError;
    message = "Pinocchio/CasADi tracing failed with an unknown C++ exception";
  }
  Py_END_ALLOW_THREADS

  if (exc_type) {
    PyObject *msg = PyUnicode_DecodeUTF8(message.data(), static_cast<Py_ssize_t>(message.size()),
                                         "replace");
    if (msg) {
      PyErr_SetObject(exc_type, msg);
      Py_DECREF(msg);
    }
    return nullptr;
  }

  PyObject *dict = PyDict_New();
  if (!dict) return nullptr;
  for (const auto &kv : result) {
    PyObject *key = PyUnicode_DecodeUTF8(kv.first.data(), static_cast<Py_ssize_t>(kv.first.size()),
                                         "strict");
    // casadi's serialization is ASCII text (each byte written as two letters
    // 'a'..'p'), so it crosses as str; anything else would mean a format change.
    PyObject *val = nullptr;
    if (is_ascii(kv.second))
      val = PyUnicode_FromStringAndSize(kv.second.data(), static_cast<Py_ssize_t>(kv.second.size()));
    else
      PyErr_SetString(PyExc_RuntimeError,
                      "casadi::Function::serialize() returned non-ASCII text; this bridge "
                      "expects casadi's text serialization format");
    const int rc = (key && val) ? PyDict_SetItem(dict, key, val) : -1;
    Py_XDECREF(key);
    Py_XDECREF(val);
    if (rc < 0) {
      Py_DECREF(dict);
      return nullptr;
    }
  }
  return dict;
}

PyObject *py_casadi_runtime_version(PyObject * /*self*/, PyObject * /*unused*/) {
  try {
    return PyUnicode_FromString(casadi::CasadiMeta::version());
  } catch (...) {
    PyErr_SetString(PyExc_RuntimeError, "casadi::CasadiMeta::version() failed");
    return nullptr;
  }
}

PyMethodDef methods[] = {
  {"build", reinterpret_cast<PyCFunction>(reinterpret_cast<void (*)(void)>(py_build)),
   METH_VARARGS | METH_KEYWORDS, build_doc},
  {"casadi_runtime_version", py_casadi_runtime_version, METH_NOARGS,
   "Version string of the libcasadi loaded in this process (casadi::CasadiMeta::version())."},
  {nullptr, nullptr, 0, nullptr}};

PyModuleDef module_def = {
  PyModuleDef_HEAD_INIT,
  "_pinocchio_casadi",
  "Pinocchio algorithms traced over casadi.SX (see ollie_mb.symbolic).",
  -1,
  methods,
  nullptr,
  nullptr,
  nullptr,
  nullptr};

}  // namespace

PyMODINIT_FUNC PyInit__pinocchio_casadi(void) {
  PyObject *m = PyModule_Create(&module_def);
  if (!m) return nullptr;
  if (PyModule_AddStringConstant(m, "casadi_version", OLLIE_BUILT_CASADI_VERSION) < 0 ||
      PyModule_AddStringConstant(m, "pinocchio_version", OLLIE_BUILT_PINOCCHIO_VERSION) < 0) {
    Py_DECREF(m);
    return nullptr;
  }
  return m;
}
