#include "formation/trainer/config.h"

#include <set>
#include <stdexcept>

#include "formation/envs/robot_model.h"
#include "formation/lib/replay.h"

namespace formation::trainer {
namespace {

using C = TrainConfig;

// A list of numbers, with per-item range and count checks.
template <class T>
std::vector<T> parse_list(const std::string& raw, const std::string& where, const std::string& key,
                          const std::string& range, double lo, double hi, std::size_t min_count,
                          std::size_t max_count) {
  std::vector<T> out;
  for (const std::string& item : param_detail::split_list(raw)) {
    T value{};
    if (!param_detail::parse_number(item, value) || static_cast<double>(value) < lo ||
        static_cast<double>(value) > hi) {
      param_detail::bad_value(where, key, raw, range);
    }
    out.push_back(value);
  }
  if (out.size() < min_count || out.size() > max_count) {
    param_detail::bad_value(where, key, raw, range);
  }
  return out;
}

// f_i as a flat list x0, y0, x1, y1, ...
TrainParam offsets_param() {
  const std::string range = "2..64 (x, y) pairs in [-1000, 1000] m, one per robot";
  TrainParam p{"offsets", "env", "formation slots f_i as x0, y0, x1, y1, ... (Table II)",
               range,     {},    {}};
  p.set = [range](C& c, const std::string& text, const std::string& where) {
    const auto values = parse_list<float>(text, where, "offsets", range, -1000, 1000, 4, 128);
    if (values.size() % 2 != 0) param_detail::bad_value(where, "offsets", text, range);
    c.env.offsets.clear();
    for (std::size_t i = 0; i < values.size(); i += 2)
      c.env.offsets.push_back({values[i], values[i + 1]});
  };
  p.toml = [](const C& c) {
    std::string s = "[";
    for (std::size_t i = 0; i < c.env.offsets.size(); ++i) {
      s += (i ? ", " : "") + param_detail::number_text(c.env.offsets[i].x) + ", " +
           param_detail::number_text(c.env.offsets[i].y);
    }
    return s + "]";
  };
  return p;
}

// Custom graph edges as a flat list a0, b0, a1, b1, ...
TrainParam edges_param() {
  const std::string range = "pairs of robot indices in [0, 63] (graph = custom)";
  TrainParam p{"edges", "env", "edges of a custom graph as a0, b0, a1, b1, ... (0-based)",
               range,   {},    {}};
  p.set = [range](C& c, const std::string& text, const std::string& where) {
    const auto values = parse_list<int>(text, where, "edges", range, 0, 63, 0, 4096);
    if (values.size() % 2 != 0) param_detail::bad_value(where, "edges", text, range);
    c.env.edges.clear();
    for (std::size_t i = 0; i < values.size(); i += 2)
      c.env.edges.push_back({values[i], values[i + 1]});
  };
  p.toml = [](const C& c) {
    std::string s = "[";
    for (std::size_t i = 0; i < c.env.edges.size(); ++i) {
      s += (i ? ", " : "") + std::to_string(c.env.edges[i].a) + ", " +
           std::to_string(c.env.edges[i].b);
    }
    return s + "]";
  };
  return p;
}

void add_env_params(std::vector<TrainParam>& t) {
  const std::string env = "env";
  t.push_back(int_param<C>(
      "robots", env, "robots per formation (N)", 2, 64,
      [](C & c) -> auto& { return c.env.num_robots; }));
  t.push_back(real_param<C>(
      "dt", env, "step length (s)", 0, 10, true, false, [](C & c) -> auto& { return c.env.dt; }));
  t.push_back(real_param<C>(
      "hand-offset", env, "hand point ahead of the axle, d (m)", 0, 10, true, false,
      [](C & c) -> auto& { return c.env.hand_offset; }));
  t.push_back(real_param<C>(
      "v-max", env, "bound on the hand-point speed ||a|| (m/s)", 0, 100, true, false,
      [](C & c) -> auto& { return c.env.v_max; }));
  t.push_back(real_param<C>(
      "omega-max", env, "turn-rate bound (rad/s)", 0, 100, true, false,
      [](C & c) -> auto& { return c.env.omega_max; }));
  t.push_back(choice_param<C, envs::GraphKind>(
      "graph", env, "communication graph",
      {{"ring", envs::GraphKind::ring},
       {"complete", envs::GraphKind::complete},
       {"line", envs::GraphKind::line},
       {"star", envs::GraphKind::star},
       {"custom", envs::GraphKind::custom}},
      [](C & c) -> auto& { return c.env.graph; }));
  t.push_back(edges_param());
  t.push_back(offsets_param());
  t.push_back(real_param<C>(
      "consensus-gain", env, "consensus gain kappa", 0, 1000, false, false,
      [](C & c) -> auto& { return c.env.consensus_gain; }));
  t.push_back(real_param<C>(
      "reference-gain", env, "reference gain kappa0 of informed robots", 0, 1000, false, false,
      [](C & c) -> auto& { return c.env.reference_gain; }));
  t.push_back(int_list_param<C>(
      "informed", env, "robots that observe the reference (0-based)", 0, 63, 0, 64,
      [](C & c) -> auto& { return c.env.informed; }));
  t.push_back(choice_param<C, envs::ReferenceKind>(
      "reference", env, "formation reference motion",
      {{"static", envs::ReferenceKind::static_point},
       {"line", envs::ReferenceKind::line},
       {"circle", envs::ReferenceKind::circle}},
      [](C & c) -> auto& { return c.env.reference.kind; }));
  t.push_back(real_param<C>(
      "reference-x0", env, "reference point / circle centre x (m)", -1e6, 1e6, false, false,
      [](C & c) -> auto& { return c.env.reference.x0; }));
  t.push_back(real_param<C>(
      "reference-y0", env, "reference point / circle centre y (m)", -1e6, 1e6, false, false,
      [](C & c) -> auto& { return c.env.reference.y0; }));
  t.push_back(real_param<C>(
      "reference-theta0", env, "formation heading at t = 0 (rad)", -100, 100, false, false,
      [](C & c) -> auto& { return c.env.reference.theta0; }));
  t.push_back(real_param<C>(
      "reference-vx", env, "line reference velocity x (m/s)", -100, 100, false, false,
      [](C & c) -> auto& { return c.env.reference.vx; }));
  t.push_back(real_param<C>(
      "reference-vy", env, "line reference velocity y (m/s)", -100, 100, false, false,
      [](C & c) -> auto& { return c.env.reference.vy; }));
  t.push_back(real_param<C>(
      "reference-radius", env, "circle reference radius (m)", 0, 1e6, false, false,
      [](C & c) -> auto& { return c.env.reference.radius; }));
  t.push_back(real_param<C>(
      "reference-angular-speed", env, "circle reference speed w (rad/s)", -100, 100, false, false,
      [](C & c) -> auto& { return c.env.reference.angular_speed; }));
  t.push_back(real_param<C>(
      "reference-phase", env, "circle reference phase (rad)", -100, 100, false, false,
      [](C & c) -> auto& { return c.env.reference.phase; }));
  t.push_back(real_param<C>(
      "error-weight", env, "reward weight of the formation error", 0, 1e6, false, false,
      [](C & c) -> auto& { return c.env.error_weight; }));
  t.push_back(real_param<C>(
      "collision-weight", env, "reward penalty per robot inside r-safe (c_col)", 0, 1e6, false,
      false, [](C & c) -> auto& { return c.env.collision_weight; }));
  t.push_back(real_param<C>(
      "control-weight", env, "reward weight of ||a||^2 (c_u)", 0, 1e6, false, false,
      [](C & c) -> auto& { return c.env.control_weight; }));
  t.push_back(real_param<C>(
      "precision-weight", env, "reward weight of min(e, precision-radius) (w_p, ours)", 0, 1e6,
      false, false, [](C & c) -> auto& { return c.env.precision_weight; }));
  t.push_back(real_param<C>(
      "precision-radius", env, "error below which the precision term acts (m)", 0, 1e6, true, false,
      [](C & c) -> auto& { return c.env.precision_radius; }));
  t.push_back(real_param<C>(
      "r-safe", env, "reward's safety distance between axles (m)", 0, 100, false, false,
      [](C & c) -> auto& { return c.env.r_safe; }));
  t.push_back(real_param<C>(
      "r-col", env, "collision distance between axles (m)", 0, 100, false, false,
      [](C & c) -> auto& { return c.env.r_col; }));
  t.push_back(int_param<C>(
      "horizon", env, "steps per episode (T)", 1, 1000000,
      [](C & c) -> auto& { return c.env.horizon; }));
  t.push_back(real_param<C>(
      "initial-half-width", env, "initial positions in a square of side 2x (m)", 0, 1e4, true,
      false, [](C & c) -> auto& { return c.env.initial_half_width; }));
  t.push_back(real_param<C>(
      "initial-min-distance", env, "initial axle centres at least this far apart (m)", 0, 1e4, true,
      false, [](C & c) -> auto& { return c.env.initial_min_distance; }));
  t.push_back(int_param<C>(
      "max-initial-attempts", env, "rejection rounds for a start", 1, 1000000,
      [](C & c) -> auto& { return c.env.max_initial_attempts; }));
  t.push_back(real_param<C>(
      "sensing-radius", env, "robots farther away read as (0, 0); 0 = all", 0, 1e6, false, false,
      [](C & c) -> auto& { return c.env.sensing_radius; }));
  t.push_back(real_param<C>(
      "formation-threshold", env, "'in formation' below this error (m)", 0, 100, true, false,
      [](C & c) -> auto& { return c.env.formation_threshold; }));
}

void add_learner_params(std::vector<TrainParam>& t) {
  const std::string l = "learner";
  t.push_back(choice_param<C, maddpg::Algo>(
      "algo", l, "centralized MADDPG or independent DDPG",
      {{"maddpg", maddpg::Algo::maddpg}, {"ddpg", maddpg::Algo::ddpg}},
      [](C & c) -> auto& { return c.learner.algo; }));
  t.push_back(choice_param<C, maddpg::PolicyKnowledge>(
      "policy-knowledge", l, "other agents' actions in the target: known actors or inferred",
      {{"known", maddpg::PolicyKnowledge::known}, {"inferred", maddpg::PolicyKnowledge::inferred}},
      [](C & c) -> auto& { return c.learner.policy_knowledge; }));
  t.push_back(int_list_param<C>(
      "actor-hidden", l, "actor hidden layer widths (ReLU)", 1, 4096, 1, 8,
      [](C & c) -> auto& { return c.learner.actor_hidden; }));
  t.push_back(int_list_param<C>(
      "critic-hidden", l, "critic hidden layer widths (ReLU)", 1, 4096, 1, 8,
      [](C & c) -> auto& { return c.learner.critic_hidden; }));
  t.push_back(int_list_param<C>(
      "approx-hidden", l, "policy-approximation hidden widths (ReLU)", 1, 4096, 1, 8,
      [](C & c) -> auto& { return c.learner.approx_hidden; }));
  t.push_back(real_param<C>(
      "actor-lr", l, "Adam learning rate of the actors", 0, 1, false, false,
      [](C & c) -> auto& { return c.learner.lr_actor; }));
  t.push_back(real_param<C>(
      "critic-lr", l, "Adam learning rate of the critics", 0, 1, false, false,
      [](C & c) -> auto& { return c.learner.lr_critic; }));
  t.push_back(real_param<C>(
      "approx-lr", l, "Adam learning rate of the approximations", 0, 1, false, false,
      [](C & c) -> auto& { return c.learner.lr_approx; }));
  t.push_back(real_param<C>(
      "gamma", l, "discount factor", 0, 1, false, false,
      [](C & c) -> auto& { return c.learner.gamma; }));
  t.push_back(real_param<C>(
      "tau", l, "Polyak factor of the targets", 0, 1, false, false,
      [](C & c) -> auto& { return c.learner.tau; }));
  t.push_back(int_param<C>(
      "batch-size", l, "minibatch size", 1, 1 << 20,
      [](C & c) -> auto& { return c.learner.batch_size; }));
  t.push_back(int_param<C>(
      "block-size", l, "minibatch rows per gradient block (part of the bits)", 1, 1 << 20,
      [](C & c) -> auto& { return c.learner.block_size; }));
  t.push_back(real_param<C>(
      "grad-clip", l, "global gradient-norm clip per network (0 = off)", 0, 1e9, false, false,
      [](C & c) -> auto& { return c.learner.grad_clip; }));
  t.push_back(real_param<C>(
      "noise-std-initial", l, "exploration noise std at the start", 0, 1e6, false, false,
      [](C & c) -> auto& { return c.learner.noise_std_initial; }));
  t.push_back(real_param<C>(
      "noise-std-final", l, "exploration noise std after the decay", 0, 1e6, false, false,
      [](C & c) -> auto& { return c.learner.noise_std_final; }));
  t.push_back(int_param<C>(
      "noise-decay-steps", l,
      "iterations of the linear noise decay (absolute, not scaled by --iterations)", 0,
      std::int64_t{1} << 48, [](C & c) -> auto& { return c.learner.noise_decay_steps; }));
  t.push_back(int_param<C>(
      "lr-decay-start", l, "update count where the learning-rate decay starts", std::int64_t{0},
      std::int64_t{1} << 48, [](C & c) -> auto& { return c.learner.lr_decay_start; }));
  t.push_back(int_param<C>(
      "lr-decay-end", l,
      "update count where the decay reaches lr-final-fraction (<= lr-decay-start: no decay)",
      std::int64_t{0}, std::int64_t{1} << 48,
      [](C & c) -> auto& { return c.learner.lr_decay_end; }));
  t.push_back(real_param<C>(
      "lr-final-fraction", l, "learning-rate factor at and after lr-decay-end", 0, 1, false, false,
      [](C & c) -> auto& { return c.learner.lr_final_fraction; }));
  t.push_back(int_param<C>(
      "approx-window", l,
      "inferred mode: the approximations fit the newest this many transitions (0 = all)",
      std::int64_t{0}, std::int64_t{100000000},
      [](C & c) -> auto& { return c.learner.approx_window; }));
  t.push_back(real_param<C>(
      "entropy-lambda", l, "entropy bonus of the approximations (lambda)", 0, 1e3, false, false,
      [](C & c) -> auto& { return c.learner.entropy_lambda; }));
  t.push_back(real_param<C>(
      "approx-std-min", l, "lower squash bound of the approximations' std", 0, 1e3, true, false,
      [](C & c) -> auto& { return c.learner.approx_std_min; }));
  t.push_back(real_param<C>(
      "approx-std-max", l, "upper squash bound of the approximations' std", 0, 1e3, true, false,
      [](C & c) -> auto& { return c.learner.approx_std_max; }));
}

std::vector<TrainParam> make_table() {
  std::vector<TrainParam> t;
  const std::string run = "run";
  t.push_back(u64_param<C>(
      "seed", run, "master seed of every random stream",
      [](C & c) -> auto& { return c.run.seed; }));
  t.push_back(int_param<C>(
      "threads", run, "worker threads (results do not depend on it)", 1, 256,
      [](C & c) -> auto& { return c.run.threads; }));
  t.push_back(choice_param<C, par::Backend>(
      "backend", run, "threading runtime (results do not depend on it)",
      {{"omp", par::Backend::openmp}, {"tbb", par::Backend::tbb}},
      [](C & c) -> auto& { return c.run.backend; }));
  t.push_back(choice_param<C, maddpg::ExportWeights>(
      "export-actor", run, "actor.bin holds the online actors or their Polyak-averaged targets",
      {{"target", maddpg::ExportWeights::target}, {"online", maddpg::ExportWeights::online}},
      [](C & c) -> auto& { return c.run.export_actor; }));
  t.push_back(int_param<C>(
      "iterations", run, "iterations to train (one batch step + U updates)", 1, 1000000000,
      [](C & c) -> auto& { return c.run.iterations; }));
  t.push_back(int_param<C>(
      "formations", run, "formations stepped per iteration (B)", 1, 1 << 22,
      [](C & c) -> auto& { return c.run.formations; }));
  t.push_back(int_param<C>(
      "updates-per-iteration", run, "gradient updates per iteration (U)", 0, 1000,
      [](C & c) -> auto& { return c.run.updates_per_iteration; }));
  t.push_back(int_param<C>(
      "warmup-iterations", run, "iterations before the first update", 0, 1000000000,
      [](C & c) -> auto& { return c.run.warmup_iterations; }));
  t.push_back(int_param<C>(
      "replay-capacity", run, "replay buffer size in transitions", 1, replay::max_replay_capacity,
      [](C & c) -> auto& { return c.run.replay_capacity; }));
  t.push_back(int_param<C>(
      "env-block-size", run, "formations per parallel block of the env step", 1, 65536,
      [](C & c) -> auto& { return c.run.env_block_size; }));
  t.push_back(int_param<C>(
      "log-every", run, "iterations per metrics line", 1, 1000000000,
      [](C & c) -> auto& { return c.run.log_every; }));
  t.push_back(int_param<C>(
      "checkpoint-every", run, "iterations per full checkpoint", 1, 1000000000,
      [](C & c) -> auto& { return c.run.checkpoint_every; }));
  t.push_back(int_param<C>(
      "keep-checkpoints", run, "full checkpoints kept", 1, 1000,
      [](C & c) -> auto& { return c.run.keep_checkpoints; }));
  t.push_back(int_param<C>(
      "eval-episodes", run, "held-out episodes evaluated at the end (0 = none)", 0, 100000,
      [](C & c) -> auto& { return c.run.eval_episodes; }));
  t.push_back(bool_param<C>(
      "plot", run, "draw the learning curve at the end",
      [](C & c) -> auto& { return c.run.plot; }));
  add_env_params(t);
  add_learner_params(t);
  return t;
}

}  // namespace

envs::FormationParams TrainConfig::default_env() {
  envs::FormationParams e;
  e.r_safe = 1.5F;
  // Training and held-out starts keep pairs 1.5 m apart, as in every tuning run
  // (docs/trainer.md); `formation eval --set initial-min-distance=0.6` evaluates on design.md's.
  e.initial_min_distance = 1.5F;
  e.collision_weight = 5.0F;
  // A steeper error slope inside 0.3 m of the slot (docs/trainer.md, tuning round 4): without it
  // the inferred mode ends 0.124 m off on average, with it 0.08-0.09 m.
  e.precision_weight = 2.0F;
  e.precision_radius = 0.3F;
  return e;
}

maddpg::MaddpgConfig TrainConfig::default_learner() {
  maddpg::MaddpgConfig l;
  l.policy_knowledge = maddpg::PolicyKnowledge::inferred;  // the paper's mode
  l.lr_actor = 1e-3F;
  l.lr_critic = 1e-3F;
  l.lr_approx = 1e-3F;
  l.batch_size = 256;
  l.noise_std_initial = 0.5F;
  l.noise_std_final = 0.05F;
  l.noise_decay_steps = 10000;
  return l;
}

maddpg::MaddpgConfig learner_config(const TrainConfig& config) {
  maddpg::MaddpgConfig l = config.learner;
  l.num_agents = config.env.num_robots;
  l.obs_dim = envs::observation_dim(config.env);
  l.act_dim = 2;
  l.action_scale = config.env.v_max;
  l.max_act_batch = config.run.formations;
  l.seed = config.run.seed;
  return l;
}

const std::vector<TrainParam>& train_params() {
  static const std::vector<TrainParam> table = make_table();
  return table;
}

bool may_change_on_resume(const std::string& key) {
  static const std::set<std::string> keys = {"iterations", "threads", "backend", "plot",
                                             "eval-episodes"};
  return keys.count(key) > 0;
}

void apply_value(TrainConfig& config, const std::string& key, const std::string& value,
                 const std::string& where) {
  for (const TrainParam& p : train_params()) {
    if (p.key == key) {
      p.set(config, value, where);
      return;
    }
  }
  throw UsageError(where + ": unknown key '" + key + "' (formation train --help lists the keys)");
}

void apply_entries(TrainConfig& config, const std::vector<FlatTomlEntry>& entries,
                   const std::string& where) {
  for (const FlatTomlEntry& e : entries) {
    apply_value(config, e.key, e.value, where + ":" + std::to_string(e.line));
  }
}

void validate(const TrainConfig& config) {
  try {
    envs::validate(config.env);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("config: ") + e.what());
  }
  const maddpg::MaddpgConfig l = learner_config(config);
  if (l.policy_knowledge == maddpg::PolicyKnowledge::inferred && l.algo == maddpg::Algo::ddpg) {
    throw UsageError(
        "config: policy-knowledge = inferred needs algo = maddpg (valid with ddpg: "
        "policy-knowledge = known)");
  }
  if (l.approx_std_max <= l.approx_std_min) {
    throw UsageError(
        "config: approx-std-max must be > approx-std-min (valid: (approx-std-min, 1e3])");
  }
  try {
    l.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("config: ") + e.what());
  }
  if (config.run.env_block_size > config.run.formations && config.run.formations > 0) {
    // A block larger than B is fine (one block).
  }
  try {
    replay::validate(
        {config.env.num_robots, envs::observation_dim(config.env), 2, config.run.replay_capacity});
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("config: replay-capacity: ") + e.what());
  }
}

std::string to_toml(const TrainConfig& config) {
  std::string out = "# formation train: effective configuration (loads back with --config)\n";
  std::string group;
  for (const TrainParam& p : train_params()) {
    if (p.group != group) {
      group = p.group;
      out += "\n# ---- " + group + "\n";
    }
    out += p.key + " = " + p.toml(config) + "  # " + p.range + "\n";
  }
  return out;
}

TrainConfig config_from_toml_text(const std::string& text, const std::string& where) {
  TrainConfig config;
  apply_entries(config, parse_flat_toml(text, where), where);
  validate(config);
  return config;
}

std::map<std::string, std::string> env_param_texts(const TrainConfig& config) {
  std::map<std::string, std::string> out;
  for (const TrainParam& p : train_params()) {
    if (p.group == "env") out[std::string(kEnvKeyPrefix) + p.key] = p.toml(config);
  }
  return out;
}

envs::FormationParams env_params_from_texts(const std::map<std::string, std::string>& texts,
                                            const std::string& where) {
  TrainConfig config;
  for (const auto& [full_key, value] : texts) {
    if (full_key.rfind(kEnvKeyPrefix, 0) != 0) continue;  // deploy's keys: same values
    const std::string key = full_key.substr(std::string(kEnvKeyPrefix).size());
    // The TOML literal of a string is quoted; apply_value takes the unquoted text.
    std::string text = value;
    if (text.size() >= 2 && text.front() == '"' && text.back() == '"') {
      text = text.substr(1, text.size() - 2);
    }
    bool known = false;
    for (const TrainParam& p : train_params()) {
      if (p.key == key && p.group == "env") known = true;
    }
    if (!known) throw UsageError(where + ": unknown environment key '" + key + "'");
    apply_value(config, key, text, where);
  }
  try {
    envs::validate(config.env);
  } catch (const std::invalid_argument& e) {
    throw UsageError(where + ": " + e.what());
  }
  return config.env;
}

}  // namespace formation::trainer
