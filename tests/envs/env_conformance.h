// The test set every batched environment runs, written once (as EnvPool's shared env tests are)
// and instantiated per env with a traits struct:
//   (a) the batched step equals the env's scalar reference step, bit for bit;
//   (b) the same bits for every thread count and both backends, and sub-env k the same for every
//       number of sub-envs and block size;
//   (c) no heap allocation per step once warmed up, resets included;
//   (d) an env restored from a state saved at step k continues exactly as the uninterrupted one.
// Instantiate it in a test binary that links formation_test_support (the counting allocator):
//   INSTANTIATE_TYPED_TEST_SUITE_P(MyEnv, EnvConformance, ::testing::Types<MyEnvTraits>);
//
// A traits struct T provides (Env is the batched env, its sub-envs are numbered k = 0..B-1):
//   struct Case { std::string name; int num_envs; int block_size; int steps; ... };
//     One configuration; the rest of it is the env's own business (parameters, seed, ...).
//   static std::vector<Case> reference_cases();  // (a); each must reach an episode end
//   static Case determinism_case();              // (b), (d); steps > 40 and reaches an episode end
//   static Case allocation_case();               // (c); an episode ends within 40 steps
//   static Env make(const Case&, int num_envs, int block_size);
//   static std::int64_t action_size(const Env&);
//   // Actions of every sub-env at `step`: a pure function of (k, step), so sub-env k gets the
//   // same actions for any B; they should include invalid ones (non-finite, out of range).
//   // No allocation (it runs inside the counted window of (c)).
//   static void actions(const Env&, int step, std::span<float> out);
//   static void step(Env&, const par::Executor&, std::span<const float> actions);
//   // Everything observable, the last step's outputs and the whole state, in the
//   // sub-env-innermost layout (add_state, add_output, add_counter below).
//   static Record record(const Env&);
//   static std::uint64_t episodes_ended(const Env&);  // over all sub-envs, since construction
//   // The scalar reference of a whole batch: the same record from plain per-sub-env code.
//   using Reference;
//   static Reference reference(const Case&);
//   static void reference_step(Reference&, std::span<const float> actions);
//   static Record reference_record(const Reference&);
//   // What a case is meant to exercise did happen (resets, invalid actions, ...); gtest asserts.
//   static void expect_case_covered(const Case&, const Env&);
//   // A checkpoint of the env and its restore into an env made from the same case.
//   using Saved;
//   static Saved save(const Env&);
//   static void restore(Env&, const Saved&);
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "formation/par/parallel.h"
#include "support/alloc_counter.h"

namespace formation::envs::conformance {

// One named array of an env's outputs or state as raw bits, so that NaN payloads and the sign of
// zero compare too.
struct Field {
  std::string name;
  bool per_env = true;       // element j of sub-env k at j * B + k; otherwise one batch-wide value
  bool step_output = false;  // a result of the last step, not part of the state a restore sets
  std::vector<std::uint64_t> bits;
};
using Record = std::vector<Field>;

template <class T>
std::uint64_t bits_of(T value) {
  static_assert(std::is_arithmetic_v<T>);
  if constexpr (std::is_floating_point_v<T>) {
    std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t> b;
    std::memcpy(&b, &value, sizeof b);
    return b;
  } else {
    return static_cast<std::uint64_t>(value);
  }
}

template <class T>
Field field_of(std::string name, std::span<const T> values, bool per_env, bool step_output) {
  Field field{std::move(name), per_env, step_output, {}};
  field.bits.reserve(values.size());
  for (const T& v : values) field.bits.push_back(bits_of(v));
  return field;
}

// Per-sub-env state (observations derived from the state count as state).
template <class T>
void add_state(Record& record, std::string name, std::span<const T> values) {
  record.push_back(field_of(std::move(name), values, true, false));
}
// Per-sub-env result of the last step.
template <class T>
void add_output(Record& record, std::string name, std::span<const T> values) {
  record.push_back(field_of(std::move(name), values, true, true));
}
// A batch-wide value of the state (a counter).
template <class T>
void add_counter(Record& record, std::string name, T value) {
  record.push_back(field_of(std::move(name), std::span<const T>(&value, 1), false, false));
}

// The record without the last step's results: what a restore must reproduce.
inline Record state_part(const Record& record) {
  Record out;
  for (const Field& f : record) {
    if (!f.step_output) out.push_back(f);
  }
  return out;
}

// Sub-env k's part of a record of B sub-envs (the batch-wide fields dropped).
inline Record slice(const Record& record, int num_envs, int k) {
  Record out;
  for (const Field& f : record) {
    if (!f.per_env) continue;
    Field part{f.name, true, f.step_output, {}};
    for (std::size_t at = static_cast<std::size_t>(k); at < f.bits.size();
         at += static_cast<std::size_t>(num_envs)) {
      part.bits.push_back(f.bits[at]);
    }
    out.push_back(std::move(part));
  }
  return out;
}

// Names the first field and element that differ.
inline ::testing::AssertionResult same_record(const Record& got, const Record& want) {
  if (got.size() != want.size()) {
    return ::testing::AssertionFailure()
           << got.size() << " fields, expected " << want.size() << " fields";
  }
  for (std::size_t f = 0; f < got.size(); ++f) {
    if (got[f].name != want[f].name) {
      return ::testing::AssertionFailure()
             << "field " << f << " is " << got[f].name << ", expected " << want[f].name;
    }
    if (got[f].bits.size() != want[f].bits.size()) {
      return ::testing::AssertionFailure() << got[f].name << " has " << got[f].bits.size()
                                           << " values, expected " << want[f].bits.size();
    }
    for (std::size_t at = 0; at < got[f].bits.size(); ++at) {
      if (got[f].bits[at] != want[f].bits[at]) {
        char text[80];
        std::snprintf(text, sizeof text, "has bits 0x%llx, expected 0x%llx",
                      static_cast<unsigned long long>(got[f].bits[at]),
                      static_cast<unsigned long long>(want[f].bits[at]));
        return ::testing::AssertionFailure() << got[f].name << "[" << at << "] " << text;
      }
    }
  }
  return ::testing::AssertionSuccess();
}

template <class T>
class EnvConformance : public ::testing::Test {};
TYPED_TEST_SUITE_P(EnvConformance);

// (a) Every output and the whole state after every step equal the scalar reference's, resets
// included, from the initial state on.
TYPED_TEST_P(EnvConformance, BatchedStepEqualsTheScalarReference) {
  using T = TypeParam;
  for (const typename T::Case& c : T::reference_cases()) {
    SCOPED_TRACE(c.name);
    auto env = T::make(c, c.num_envs, c.block_size);
    auto reference = T::reference(c);
    ASSERT_TRUE(same_record(T::record(env), T::reference_record(reference))) << "initial state";
    const par::Executor executor({2, par::Backend::tbb});
    std::vector<float> actions(static_cast<std::size_t>(T::action_size(env)));
    for (int step = 0; step < c.steps; ++step) {
      T::actions(env, step, actions);
      T::step(env, executor, actions);
      T::reference_step(reference, actions);
      ASSERT_TRUE(same_record(T::record(env), T::reference_record(reference))) << "step " << step;
    }
    EXPECT_GT(T::episodes_ended(env), 0U) << "the case reaches no episode end";
    T::expect_case_covered(c, env);
  }
}

// (b) One thread and OpenMP is the yardstick; every other thread count and backend gives the
// same record after every step.
TYPED_TEST_P(EnvConformance, SameBitsForEveryThreadCountAndBackend) {
  using T = TypeParam;
  const typename T::Case c = T::determinism_case();
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      SCOPED_TRACE(std::string(par::to_string(backend)) + " x" + std::to_string(threads));
      auto want = T::make(c, c.num_envs, c.block_size);
      auto got = T::make(c, c.num_envs, c.block_size);
      const par::Executor serial({1, par::Backend::openmp});
      const par::Executor executor({threads, backend});
      std::vector<float> actions(static_cast<std::size_t>(T::action_size(want)));
      for (int step = 0; step < c.steps; ++step) {
        T::actions(want, step, actions);
        T::step(want, serial, actions);
        T::step(got, executor, actions);
        ASSERT_TRUE(same_record(T::record(got), T::record(want))) << "step " << step;
      }
      EXPECT_GT(T::episodes_ended(want), 0U) << "the case reaches no episode end";
    }
  }
}

// (b) Sub-env k follows the same trajectory whatever the number of sub-envs and the block size.
TYPED_TEST_P(EnvConformance, SubEnvKIsTheSameForEveryBatchSizeAndBlockSize) {
  using T = TypeParam;
  const typename T::Case c = T::determinism_case();
  auto big = T::make(c, c.num_envs, c.block_size);
  const par::Executor parallel({2, par::Backend::tbb});
  const par::Executor serial;
  struct Small {
    int num_envs;
    int block_size;
    decltype(T::make(c, 1, 1)) env;
  };
  std::vector<Small> small;
  for (int num_envs : {1, 7}) {
    for (int block_size : {1, 4, 256}) {
      ASSERT_LT(num_envs, c.num_envs);
      small.push_back({num_envs, block_size, T::make(c, num_envs, block_size)});
    }
  }
  std::vector<float> big_actions(static_cast<std::size_t>(T::action_size(big)));
  std::vector<float> actions;
  for (int step = 0; step < c.steps; ++step) {
    T::actions(big, step, big_actions);
    T::step(big, parallel, big_actions);
    const Record big_record = T::record(big);
    for (Small& s : small) {
      actions.resize(static_cast<std::size_t>(T::action_size(s.env)));
      T::actions(s.env, step, actions);
      T::step(s.env, serial, actions);
      const Record record = T::record(s.env);
      for (int k = 0; k < s.num_envs; ++k) {
        ASSERT_TRUE(same_record(slice(record, s.num_envs, k), slice(big_record, c.num_envs, k)))
            << "B = " << s.num_envs << ", block size " << s.block_size << ", sub-env " << k
            << ", step " << step;
      }
    }
  }
  EXPECT_GT(T::episodes_ended(big), 0U) << "the case reaches no episode end";
}

// (c) Once the thread pools run, a step allocates nothing, for both backends, episode ends and
// invalid actions included.
TYPED_TEST_P(EnvConformance, NoHeapAllocationPerStep) {
  using T = TypeParam;
  const typename T::Case c = T::allocation_case();
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2}) {
      SCOPED_TRACE(std::string(par::to_string(backend)) + " x" + std::to_string(threads));
      auto env = T::make(c, c.num_envs, c.block_size);
      const par::Executor executor({threads, backend});
      std::vector<float> actions(static_cast<std::size_t>(T::action_size(env)));
      int step = 0;
      for (; step < 3; ++step) {  // warm-up: thread pools, lazy runtime state
        T::actions(env, step, actions);
        T::step(env, executor, actions);
      }
      const std::uint64_t ended = T::episodes_ended(env);
      const std::int64_t before = test::allocation_count();
      for (; step < 43; ++step) {
        T::actions(env, step, actions);
        T::step(env, executor, actions);
      }
      const std::int64_t after = test::allocation_count();
      EXPECT_EQ(after - before, 0);
      EXPECT_GT(T::episodes_ended(env), ended) << "no episode ended inside the counted steps";
    }
  }
}

// (d) Saved at step 40 and restored into an env that has run elsewhere since, it has the same
// state, and after every further step the same record as the env that was never interrupted.
TYPED_TEST_P(EnvConformance, RestoredEnvContinuesExactly) {
  using T = TypeParam;
  const typename T::Case c = T::determinism_case();
  constexpr int saved_at = 40;
  ASSERT_GT(c.steps, saved_at);
  const par::Executor executor;
  auto uninterrupted = T::make(c, c.num_envs, c.block_size);
  std::vector<float> actions(static_cast<std::size_t>(T::action_size(uninterrupted)));
  for (int step = 0; step < saved_at; ++step) {
    T::actions(uninterrupted, step, actions);
    T::step(uninterrupted, executor, actions);
  }
  const auto saved = T::save(uninterrupted);
  auto restored = T::make(c, c.num_envs, c.block_size);
  for (int step = 0; step < 7; ++step) {  // somewhere else than the saved state
    T::actions(restored, 1000 + step, actions);
    T::step(restored, executor, actions);
  }
  T::restore(restored, saved);
  ASSERT_TRUE(same_record(state_part(T::record(restored)), state_part(T::record(uninterrupted))))
      << "restored";
  for (int step = saved_at; step < c.steps; ++step) {
    T::actions(uninterrupted, step, actions);
    T::step(uninterrupted, executor, actions);
    T::step(restored, executor, actions);
    ASSERT_TRUE(same_record(T::record(restored), T::record(uninterrupted))) << "step " << step;
  }
  EXPECT_GT(T::episodes_ended(uninterrupted), 0U) << "the case reaches no episode end";
}

REGISTER_TYPED_TEST_SUITE_P(EnvConformance, BatchedStepEqualsTheScalarReference,
                            SameBitsForEveryThreadCountAndBackend,
                            SubEnvKIsTheSameForEveryBatchSizeAndBlockSize, NoHeapAllocationPerStep,
                            RestoredEnvContinuesExactly);

}  // namespace formation::envs::conformance
