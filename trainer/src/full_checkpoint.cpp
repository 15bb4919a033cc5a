#include "formation/trainer/full_checkpoint.h"

#include "formation/core/build_info.h"
#include "formation/core/checkpoint_file.h"

namespace formation::trainer {

constexpr std::size_t kMaxConfigText = 1 << 20;
constexpr std::size_t kMaxFingerprint = 4096;

// The sections' structs through cereal (checkpoint_section.h). In this namespace rather than an
// unnamed one: cereal finds serialize() by argument-dependent lookup, which ignores the
// using-directive of an unnamed namespace.
template <class Archive>
void serialize(Archive& ar, TrainCounters& c) {
  ar(c.iteration, c.env_steps, c.episodes, c.updates);
}

template <class Archive>
void serialize(Archive& ar, MetricWindow& m) {
  ar(m.episodes, m.sum_return, m.sum_final_error, m.collided_episodes, m.collision_pair_steps,
     m.updates, m.sum_critic_loss, m.sum_actor_loss, m.sum_approx_loss, m.sum_approx_distance);
}

// "trainer.meta" after its version, which is written and checked on its own first so that a file
// of another version is named as such before its fields are parsed.
template <class Archive>
void serialize(Archive& ar, CheckpointMeta& m) {
  ar(m.counters, bounded(m.config_toml, kMaxConfigText, "config"),
     bounded(m.build_fingerprint, kMaxFingerprint, "build fingerprint"));
}

namespace {

CheckpointMeta read_meta(SectionReader& r) {
  CheckpointMeta meta;
  r.value(meta.version);
  if (meta.version != kTrainerCheckpointVersion) {
    r.fail("trainer checkpoint version " + std::to_string(meta.version),
           "version " + std::to_string(kTrainerCheckpointVersion));
  }
  r.object(meta);
  const TrainCounters& c = meta.counters;
  if (c.iteration < 0 || c.env_steps < 0 || c.episodes < 0 || c.updates < 0) {
    r.fail("negative counter", "counters >= 0");
  }
  return meta;
}

}  // namespace

void save_full_checkpoint(const std::filesystem::path& path, const TrainerState& s) {
  CheckpointWriter writer(CheckpointKind::learner_state);
  writer.add_section("trainer.meta", [&](SectionWriter& w) {
    const CheckpointMeta meta{kTrainerCheckpointVersion, s.counters, to_toml(s.config),
                              build_info::fingerprint};
    w.value(meta.version);
    w.object(meta);
  });
  writer.add_section("trainer.window", [&](SectionWriter& w) { w.object(s.window); });
  s.learner->save(writer);
  s.replay.save(writer, "replay");
  s.env->save(writer);
  writer.write(path);
}

CheckpointMeta read_checkpoint_meta(const std::filesystem::path& path) {
  return read_checkpoint_meta(CheckpointReader(path, CheckpointKind::learner_state));
}

CheckpointMeta read_checkpoint_meta(const CheckpointReader& reader) {
  CheckpointMeta meta;
  reader.read_section("trainer.meta", [&](SectionReader& r) { meta = read_meta(r); });
  return meta;
}

void load_full_checkpoint(const std::filesystem::path& path, TrainerState& s) {
  load_full_checkpoint(CheckpointReader(path, CheckpointKind::learner_state), s);
}

void load_full_checkpoint(const CheckpointReader& reader, TrainerState& s) {
  TrainCounters counters;
  reader.read_section("trainer.meta", [&](SectionReader& r) {
    const CheckpointMeta meta = read_meta(r);
    counters = meta.counters;
    const std::string& config = meta.config_toml;
    // Everything that shapes the trained bits must match; the resume-changeable keys may not.
    const TrainConfig stored = [&] {
      try {
        return config_from_toml_text(config, reader.name() + " (stored config)");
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
  reader.read_section("trainer.window", [&](SectionReader& r) { r.object(window); });
  s.learner->load(reader);
  s.replay.load(reader, "replay");
  s.env->load(reader);
  s.counters = counters;
  s.window = window;
}

}  // namespace formation::trainer
