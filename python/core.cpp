// The Python module's native part, `wirefit._core` (issue: analysis): a
// snapshot loaded into the learner's network (never a replay buffer) and
// evaluated over numpy arrays of states, one C++ loop per call. The same
// Learner calls as wirefit-inspect, so the same numbers.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "wirefit/common/learner.hpp"
#include "wirefit/common/snapshot.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace py = pybind11;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// A snapshot file that could not be loaded; what() is "NAME: PATH" with the
/// SnapshotError name of SNAPSHOT.md.
struct LoadError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A snapshot and the network it describes.
class PySnapshot {
 public:
  explicit PySnapshot(wirefit::Snapshot s) : snapshot_(std::move(s)) {
    learner_ = std::make_unique<wirefit::Learner>(static_cast<int>(snapshot_.state_size),
                                                  static_cast<int>(snapshot_.action_size),
                                                  wirefit::without_replay(snapshot_.parameters));
    if (learner_->restore(snapshot_) != wirefit::SnapshotError::ok) {
      throw std::invalid_argument("the snapshot does not fit its own shape");
    }
  }

  const wirefit::Snapshot& snapshot() const { return snapshot_; }
  int inputs() const { return static_cast<int>(snapshot_.state_size); }
  int actions() const { return static_cast<int>(snapshot_.action_size); }

  /// (N, inputs) from a 2-D array, or a 1-D array of one state.
  py::buffer_info rows(const Array& a, int width, const char* what) const {
    py::buffer_info b = a.request();
    if (b.ndim == 1 && b.shape[0] == width) return b;
    if (b.ndim != 2 || b.shape[1] != width) {
      throw py::value_error(std::string(what) + " must have shape (N, " + std::to_string(width) + ")");
    }
    return b;
  }
  static py::ssize_t count(const py::buffer_info& b) { return b.ndim == 1 ? 1 : b.shape[0]; }

  /// Every wire's action and value: (N, wires, actions + 1).
  py::array_t<double> wires(const Array& states) {
    const auto s = rows(states, inputs(), "states");
    const py::ssize_t n = count(s), w = snapshot_.wires(), stride = actions() + 1;
    py::array_t<double> out({n, w, stride});
    const auto* x = static_cast<const double*>(s.ptr);
    double* o = out.mutable_data();
    for (py::ssize_t i = 0; i < n; ++i) {
      check(learner_->wires({x + i * inputs(), static_cast<std::size_t>(inputs())},
                            {o + i * w * stride, static_cast<std::size_t>(w * stride)}));
    }
    return out;
  }

  /// Q(x, u) by Eq 3.1: (N,).
  py::array_t<double> q(const Array& states, const Array& actions_in) {
    const auto s = rows(states, inputs(), "states");
    const auto a = rows(actions_in, actions(), "actions");
    const py::ssize_t n = count(s);
    if (count(a) != n) throw py::value_error("states and actions must have as many rows");
    py::array_t<double> out(n);
    const auto* x = static_cast<const double*>(s.ptr);
    const auto* u = static_cast<const double*>(a.ptr);
    double* o = out.mutable_data();
    for (py::ssize_t i = 0; i < n; ++i) {
      check(learner_->q_value({x + i * inputs(), static_cast<std::size_t>(inputs())},
                              {u + i * actions(), static_cast<std::size_t>(actions())}, o + i));
    }
    return out;
  }

  /// The greedy action (the top wire's, §3.2) and its value: ((N, actions), (N,)).
  std::pair<py::array_t<double>, py::array_t<double>> greedy(const Array& states) {
    const auto s = rows(states, inputs(), "states");
    const py::ssize_t n = count(s);
    py::array_t<double> action({n, static_cast<py::ssize_t>(actions())});
    py::array_t<double> value(n);
    const auto* x = static_cast<const double*>(s.ptr);
    double* a = action.mutable_data();
    double* v = value.mutable_data();
    for (py::ssize_t i = 0; i < n; ++i) {
      wirefit::ActResult r;
      check(learner_->greedy({x + i * inputs(), static_cast<std::size_t>(inputs())},
                             {a + i * actions(), static_cast<std::size_t>(actions())}, &r));
      v[i] = r.value;
    }
    return {action, value};
  }

 private:
  static void check(wirefit::Status s) {
    if (s != wirefit::Status::ok) {
      throw py::value_error("state or action refused: " + std::string(wirefit::to_string(s)));
    }
  }

  wirefit::Snapshot snapshot_;
  std::unique_ptr<wirefit::Learner> learner_;
};

/// A copy of `v` as a 1-D numpy array.
py::array_t<double> array_of(const std::vector<double>& v) {
  return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
}

/// The recorded parameter `wanted` of `p` as a Python value.
py::object recorded_value(const wirefit::LearnerParameters& p, const char* wanted) {
  py::object out;
  wirefit::for_each_recorded_parameter(
      [&](const char* name, const auto& field) {
        if (std::strcmp(name, wanted) != 0) return;
        if constexpr (std::is_enum_v<std::decay_t<decltype(field)>>) {
          out = py::str(wirefit::mode_name(field));
        } else {
          out = py::cast(field);
        }
      },
      p);
  return out;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "wirefit's native part: weight snapshots (proto/SNAPSHOT.md) evaluated over numpy arrays";
  py::register_exception<LoadError>(m, "LoadError");
  m.def(
      "load_snapshot",
      [](const std::string& path) {
        wirefit::Snapshot s;
        if (const auto e = wirefit::load_snapshot(path, s); e != wirefit::SnapshotError::ok) {
          // The error's name (SNAPSHOT.md) first, then the file.
          throw LoadError(std::string(wirefit::to_string(e)) + ": " + path);
        }
        return std::make_unique<PySnapshot>(std::move(s));
      },
      py::arg("path"));
  py::class_<PySnapshot> snapshot(m, "Snapshot");
  // The parameter record under its own names ("wires" is the method below,
  // so the count is wire_count); the derivative mode by its name.
  const wirefit::LearnerParameters defaults;
  py::list names;
  wirefit::for_each_recorded_parameter(
      [&](const char* name, const auto&) {
        const char* python_name = std::strcmp(name, "wires") == 0 ? "wire_count" : name;
        snapshot.def_property_readonly(python_name,
                                       [name](const PySnapshot& s) { return recorded_value(s.snapshot().parameters, name); });
        names.append(python_name);
      },
      defaults);
  m.attr("parameter_names") = names;
  snapshot
      .def_property_readonly("state_size", [](const PySnapshot& s) { return s.snapshot().state_size; })
      .def_property_readonly("action_size", [](const PySnapshot& s) { return s.snapshot().action_size; })
      .def_property_readonly("seed", [](const PySnapshot& s) { return s.snapshot().parameters.seed; })
      .def_property_readonly("snapshot_id", [](const PySnapshot& s) { return s.snapshot().snapshot_id; })
      .def_property_readonly("experiences", [](const PySnapshot& s) { return s.snapshot().experiences; })
      .def_property_readonly("replays", [](const PySnapshot& s) { return s.snapshot().replays; })
      .def_property_readonly("divergence_resets", [](const PySnapshot& s) { return s.snapshot().divergence_resets; })
      .def_property_readonly("weights", [](const PySnapshot& s) { return array_of(s.snapshot().weights); })
      .def_property_readonly("scaling_fixed", [](const PySnapshot& s) { return s.snapshot().scaling_fixed; })
      .def_property_readonly("reward_scale_in_use", [](const PySnapshot& s) { return s.snapshot().reward_scale; })
      .def_property_readonly("state_offset", [](const PySnapshot& s) { return array_of(s.snapshot().state_offset); })
      .def_property_readonly("state_scale", [](const PySnapshot& s) { return array_of(s.snapshot().state_scale); })
      .def("wires", &PySnapshot::wires, py::arg("states"),
           "every wire's action and value at each state: shape (N, wires, action_size + 1)")
      .def("q", &PySnapshot::q, py::arg("states"), py::arg("actions"), "Q(x, u) by Eq 3.1: shape (N,)")
      .def("greedy", &PySnapshot::greedy, py::arg("states"),
           "the greedy action and its value: shapes (N, action_size) and (N,)");
}
