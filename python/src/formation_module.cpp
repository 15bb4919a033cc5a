// The Python module formation._formation (docs/python.md): the batched environment with its
// outputs as zero-copy numpy views, and the robots' actor inference. The Python package
// (python/formation/__init__.py) re-exports it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/core/checkpoint_section.h"
#include "formation/envs/analytic_controller.h"
#include "formation/envs/formation_batch.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/par/parallel.h"

namespace py = pybind11;

namespace formation::python {
namespace {

constexpr auto f32 = static_cast<py::ssize_t>(sizeof(float));

// A Python value as the TOML text the schema parses: bools as true|false, numbers in Python's
// shortest round-trip form, strings bare (a Choice unquotes), sequences flattened into [a, b, ...]
// (so offsets=[(x0, y0), (x1, y1)] reads like the flattened TOML list).
bool is_integer(const py::handle& value) {
  return py::isinstance<py::int_>(value) ||
         py::isinstance(value, py::module_::import("numpy").attr("integer"));
}

void append_flat(const py::handle& value, std::string& out) {
  if (py::isinstance<py::str>(value) || !py::isinstance<py::sequence>(value)) {
    if (!out.empty() && out.back() != '[') out += ", ";
    if (py::isinstance<py::bool_>(value)) {
      out += value.cast<bool>() ? "true" : "false";
    } else if (py::isinstance<py::str>(value)) {
      out += value.cast<std::string>();
    } else if (is_integer(value)) {
      out += py::str(py::int_(py::reinterpret_borrow<py::object>(value))).cast<std::string>();
    } else {
      out += py::str(py::float_(py::reinterpret_borrow<py::object>(value))).cast<std::string>();
    }
    return;
  }
  for (const py::handle item : value) append_flat(item, out);
}

std::string value_text(const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (is_integer(value)) {
    return py::str(py::int_(py::reinterpret_borrow<py::object>(value))).cast<std::string>();
  }
  if (py::isinstance<py::sequence>(value) || py::isinstance<py::array>(value)) {
    std::string out = "[";
    if (py::isinstance<py::array>(value)) {
      append_flat(value.attr("tolist")(), out);
    } else {
      append_flat(value, out);
    }
    return out + "]";
  }
  return py::str(py::float_(py::reinterpret_borrow<py::object>(value))).cast<std::string>();
}

// The env schema's parameters: the defaults' texts with the keyword arguments (underscores
// spelled as the schema's dashes) put over them, parsed and validated by the schema itself.
envs::FormationParams params_from_kwargs(const py::kwargs& kwargs) {
  std::map<std::string, std::string> texts = envs::param_texts(envs::FormationParams{});
  for (const auto& [key, value] : kwargs) {
    std::string name = key.cast<std::string>();
    for (char& c : name) c = c == '_' ? '-' : c;
    texts[name] = value_text(value);
  }
  return envs::params_from_texts(texts, "FormationEnv");
}

// B formations stepped together (envs::FormationBatch) on its own executor.
struct Env {
  Env(int num_formations, std::uint64_t seed, int threads, const envs::FormationParams& params)
      : executor(par::ExecutorConfig{threads, par::Backend::openmp}),
        batch(params, num_formations, seed),
        actions(static_cast<std::size_t>(batch.action_size()), 0.0F) {}

  par::Executor executor;
  envs::FormationBatch batch;
  std::vector<float> actions;  // the batch's layout: act[(i * 2 + c) * B + k]
};

// A read-only view of memory the env owns; `owner` (the Python env) stays alive with it.
template <class T>
py::array view(const T* data, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides,
               const py::object& owner) {
  py::array out(py::dtype::of<T>(), std::move(shape), std::move(strides), data, owner);
  py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return out;
}

// obs[(i * O + f) * B + k] as [B, N, O].
py::array observation_view(const Env& env, const float* data, const py::object& owner) {
  const py::ssize_t b = env.batch.num_formations();
  const py::ssize_t n = env.batch.num_robots();
  const py::ssize_t o = env.batch.observation_dim();
  return view(data, {b, n, o}, {f32, o * b * f32, b * f32}, owner);
}

// rew[i * B + k] as [B, N].
py::array reward_view(const Env& env, const py::object& owner) {
  const py::ssize_t b = env.batch.num_formations();
  const py::ssize_t n = env.batch.num_robots();
  return view(env.batch.rewards().data(), {b, n}, {f32, b * f32}, owner);
}

py::array episode_end_view(const Env& env, const py::object& owner) {
  const py::ssize_t b = env.batch.num_formations();
  // uint8 0/1 read as numpy bool: same size, no copy.
  py::array out(py::dtype("bool"), {b}, {py::ssize_t{1}}, env.batch.episode_end().data(), owner);
  py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return out;
}

void set_actions(Env& env, const py::array_t<float, py::array::forcecast>& actions) {
  const int b = env.batch.num_formations();
  const int n = env.batch.num_robots();
  if (actions.ndim() != 3 || actions.shape(0) != b || actions.shape(1) != n ||
      actions.shape(2) != 2) {
    std::string got;
    for (py::ssize_t d = 0; d < actions.ndim(); ++d) {
      got += (d ? ", " : "") + std::to_string(actions.shape(d));
    }
    throw py::value_error("actions: shape [" + got + "], expected [" + std::to_string(b) + ", " +
                          std::to_string(n) + ", 2] (num_formations, robots, 2)");
  }
  const auto a = actions.unchecked<3>();
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < 2; ++c) {
      float* row = env.actions.data() + static_cast<std::size_t>(i * 2 + c) * b;
      for (int k = 0; k < b; ++k) row[k] = a(k, i, c);
    }
  }
}

// Trained actors of an actor.bin export, run as the robots run them (MlpInference + scale).
struct Actor {
  explicit Actor(const std::string& path) : actors(load_actor_export(path)) {
    for (int i = 0; i < actors.num_robots; ++i) {
      nets.emplace_back(actors.shapes[i], actors.params[i], max_batch);
    }
  }
  static constexpr int max_batch = 1024;
  ActorExport actors;
  std::vector<MlpInference> nets;
};

py::array_t<float> act(Actor& actor, const py::array_t<float, py::array::forcecast>& obs) {
  const int n = actor.actors.num_robots;
  const int o = actor.actors.observation_dim;
  const bool batched = obs.ndim() == 3;
  if ((obs.ndim() != 2 && obs.ndim() != 3) || obs.shape(obs.ndim() - 2) != n ||
      obs.shape(obs.ndim() - 1) != o) {
    throw py::value_error("obs: expected shape [" + std::to_string(n) + ", " + std::to_string(o) +
                          "] or [B, " + std::to_string(n) + ", " + std::to_string(o) +
                          "] (the actor's robots and observation size)");
  }
  const py::ssize_t b = batched ? obs.shape(0) : 1;
  py::array_t<float> out(batched ? std::vector<py::ssize_t>{b, n, 2}
                                 : std::vector<py::ssize_t>{n, 2});
  float* dst = out.mutable_data();
  const float* src = obs.data();
  // Element strides of the (possibly 2-d) input as [B, N, O].
  const py::ssize_t sb = batched ? obs.strides(0) / f32 : 0;
  const py::ssize_t sn = obs.strides(obs.ndim() - 2) / f32;
  const py::ssize_t so = obs.strides(obs.ndim() - 1) / f32;
  Eigen::MatrixXf x(Actor::max_batch, o);
  for (int i = 0; i < n; ++i) {
    const float scale = actor.actors.action_scale[i];
    for (py::ssize_t start = 0; start < b; start += Actor::max_batch) {
      const auto rows = static_cast<int>(std::min<py::ssize_t>(Actor::max_batch, b - start));
      for (int r = 0; r < rows; ++r) {
        for (int f = 0; f < o; ++f) x(r, f) = src[(start + r) * sb + i * sn + f * so];
      }
      const auto y = actor.nets[i].forward(x.topRows(rows));
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < 2; ++c) dst[((start + r) * n + i) * 2 + c] = scale * y(r, c);
      }
    }
  }
  return out;
}

}  // namespace
}  // namespace formation::python

PYBIND11_MODULE(_formation, m) {
  using namespace formation::python;
  namespace envs = formation::envs;
  m.doc() = "Deterministic multi-robot formation environment and actor inference (docs/python.md)";
  py::register_exception<formation::CheckpointError>(m, "CheckpointError", PyExc_ValueError);

  py::class_<Env>(m, "FormationEnv",
                  "num_formations formations stepped together; keyword arguments are the env "
                  "schema's keys with underscores for dashes (initial_min_distance=0.6)")
      .def(py::init(
               [](int num_formations, std::uint64_t seed, int threads, const py::kwargs& kwargs) {
                 if (num_formations < 1) {
                   throw py::value_error("num_formations: " + std::to_string(num_formations) +
                                         " is outside the valid range [1, inf)");
                 }
                 return std::make_unique<Env>(num_formations, seed, threads,
                                              params_from_kwargs(kwargs));
               }),
           py::kw_only(), py::arg("num_formations"), py::arg("seed") = 0, py::arg("threads") = 1)
      .def_property_readonly("num_formations",
                             [](const Env& e) { return e.batch.num_formations(); })
      .def_property_readonly("num_robots", [](const Env& e) { return e.batch.num_robots(); })
      .def_property_readonly("observation_dim",
                             [](const Env& e) { return e.batch.observation_dim(); })
      .def_property_readonly(
          "params", [](const Env& e) { return envs::param_texts(e.batch.params()); },
          "every env parameter as its TOML text (actor.bin's env section)")
      .def_property_readonly("nonfinite_actions",
                             [](const Env& e) { return e.batch.nonfinite_actions(); })
      .def(
          "reset",
          [](py::object self) {
            Env& e = self.cast<Env&>();
            e.batch.reset_all();
            return observation_view(e, e.batch.observations().data(), self);
          },
          "every formation starts its next episode; returns the observations [B, N, O]")
      .def(
          "step",
          [](py::object self, const py::array_t<float, py::array::forcecast>& actions) {
            Env& e = self.cast<Env&>();
            set_actions(e, actions);
            // The GIL stays held: a second Python thread stepping the same env would race on
            // its buffers, and the step's own threads (the executor's) need no Python.
            e.batch.step(e.executor, e.actions);
            return py::make_tuple(observation_view(e, e.batch.observations().data(), self),
                                  reward_view(e, self), episode_end_view(e, self));
          },
          py::arg("actions"),
          "actions [B, N, 2] -> (observations [B, N, O], rewards [B, N], episode_end [B]); "
          "ended formations are reset, their observations are the next episode's first")
      .def("observations",
           [](py::object self) {
             const Env& e = self.cast<const Env&>();
             return observation_view(e, e.batch.observations().data(), self);
           })
      .def("next_observations",
           [](py::object self) {
             const Env& e = self.cast<const Env&>();
             return observation_view(e, e.batch.next_observations().data(), self);
           })
      .def("rewards", [](py::object self) { return reward_view(self.cast<const Env&>(), self); })
      .def("episode_end",
           [](py::object self) { return episode_end_view(self.cast<const Env&>(), self); })
      .def(
          "analytic_actions",
          [](Env& e, float gain, bool feed_forward, bool avoidance) {
            envs::AnalyticControllerParams controller;
            controller.gain = gain;
            controller.feed_forward = feed_forward;
            controller.avoidance = avoidance;
            envs::validate(controller);
            std::vector<float> soa(e.actions.size());
            envs::analytic_actions(e.executor, e.batch, controller, soa);
            const int b = e.batch.num_formations();
            const int n = e.batch.num_robots();
            py::array_t<float> out({b, n, 2});
            float* dst = out.mutable_data();
            for (int k = 0; k < b; ++k) {
              for (int i = 0; i < n; ++i) {
                for (int c = 0; c < 2; ++c) {
                  dst[(k * n + i) * 2 + c] = soa[static_cast<std::size_t>(i * 2 + c) * b + k];
                }
              }
            }
            return out;
          },
          py::arg("gain") = 2.0F, py::arg("feed_forward") = true, py::arg("avoidance") = false,
          "the analytic baseline's actions [B, N, 2] (reads the true state)");

  py::class_<Actor>(m, "Actor", "the trained actors of an actor.bin export")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def_property_readonly("num_robots", [](const Actor& a) { return a.actors.num_robots; })
      .def_property_readonly("observation_dim",
                             [](const Actor& a) { return a.actors.observation_dim; })
      .def_property_readonly("env_params", [](const Actor& a) { return a.actors.env_params; })
      .def("act", &act, py::arg("obs"),
           "obs [N, O] or [B, N, O] -> actions [N, 2] or [B, N, 2] (a_i = scale_i * mlp_i(o_i))");
}
