#include "formation/trainer/full_checkpoint.h"

#include "formation/core/build_info.h"
#include "formation/core/checkpoint_file.h"

namespace formation::trainer {
namespace {

constexpr std::size_t kMaxConfigText = 1 << 20;

void write_counters(SectionWriter& w, const TrainCounters& c) {
  w.value(c.iteration);
  w.value(c.env_steps);
  w.value(c.episodes);
  w.value(c.updates);
}

void read_counters(SectionReader& r, TrainCounters& c) {
  r.value(c.iteration);
  r.value(c.env_steps);
  r.value(c.episodes);
  r.value(c.updates);
  if (c.iteration < 0 || c.env_steps < 0 || c.episodes < 0 || c.updates < 0) {
    r.fail("negative counter", "counters >= 0");
  }
}

}  // namespace

void save_full_checkpoint(const std::filesystem::path& path, const TrainerState& s) {
  CheckpointWriter writer(CheckpointKind::learner_state);
  writer.add_section("trainer.meta", [&](SectionWriter& w) {
    w.value(kTrainerCheckpointVersion);
    write_counters(w, s.counters);
    w.string(to_toml(s.config));
    w.string(build_info::fingerprint);
  });
  writer.add_section("trainer.window", [&](SectionWriter& w) {
    const MetricWindow& m = s.window;
    w.value(m.episodes);
    w.value(m.sum_return);
    w.value(m.sum_final_error);
    w.value(m.collided_episodes);
    w.value(m.collision_pair_steps);
    w.value(m.updates);
    w.value(m.sum_critic_loss);
    w.value(m.sum_actor_loss);
    w.value(m.sum_approx_loss);
    w.value(m.sum_approx_distance);
  });
  s.learner->save(writer);
  s.replay.save(writer, "replay");
  s.env->save(writer);
  writer.write(path);
}

CheckpointMeta read_checkpoint_meta(const std::filesystem::path& path) {
  const CheckpointReader reader(path, CheckpointKind::learner_state);
  CheckpointMeta meta;
  reader.read_section("trainer.meta", [&](SectionReader& r) {
    r.value(meta.version);
    if (meta.version != kTrainerCheckpointVersion) {
      r.fail("trainer checkpoint version " + std::to_string(meta.version),
             "version " + std::to_string(kTrainerCheckpointVersion));
    }
    read_counters(r, meta.counters);
    meta.config_toml = r.string(kMaxConfigText, "config");
    meta.build_fingerprint = r.string(4096, "build fingerprint");
  });
  return meta;
}

void load_full_checkpoint(const std::filesystem::path& path, TrainerState& s) {
  const CheckpointReader reader(path, CheckpointKind::learner_state);
  TrainCounters counters;
  reader.read_section("trainer.meta", [&](SectionReader& r) {
    std::uint32_t version = 0;
    r.value(version);
    if (version != kTrainerCheckpointVersion) {
      r.fail("trainer checkpoint version " + std::to_string(version),
             "version " + std::to_string(kTrainerCheckpointVersion));
    }
    read_counters(r, counters);
    const std::string config = r.string(kMaxConfigText, "config");
    (void)r.string(4096, "build fingerprint");
    // Everything that shapes the trained bits must match; the resume-changeable keys may not.
    const TrainConfig stored = [&] {
      try {
        return config_from_toml_text(config, path.string() + " (stored config)");
      } catch (const std::exception& e) {
        r.fail(std::string("stored config does not load: ") + e.what(), "a valid config");
      }
    }();
    const std::map<std::string, std::string> current = value_texts(s.config);
    for (const auto& [key, value] : value_texts(stored)) {
      if (may_change_on_resume(key)) continue;
      if (value != current.at(key)) {
        r.fail("was trained with " + key + " = " + value,
               key + " = " + current.at(key) + " as in config.toml");
      }
    }
  });
  MetricWindow window;
  reader.read_section("trainer.window", [&](SectionReader& r) {
    r.value(window.episodes);
    r.value(window.sum_return);
    r.value(window.sum_final_error);
    r.value(window.collided_episodes);
    r.value(window.collision_pair_steps);
    r.value(window.updates);
    r.value(window.sum_critic_loss);
    r.value(window.sum_actor_loss);
    r.value(window.sum_approx_loss);
    r.value(window.sum_approx_distance);
  });
  s.learner->load(reader);
  s.replay.load(reader, "replay");
  s.env->load(reader);
  s.counters = counters;
  s.window = window;
}

}  // namespace formation::trainer
