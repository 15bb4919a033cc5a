"""The Python module against the C++ environment it wraps (docs/python.md)."""

import os
import subprocess

import numpy as np
import pytest

import formation

B, N, O = 5, 4, 12  # default parameters: 4 robots, observation 2N + 4


def fixed_actions(t, b=B, n=N):
    """The action sequence of bits_helper.cpp: exact arithmetic, the same floats as C++."""
    k = np.arange(b)[:, None, None]
    i = np.arange(n)[None, :, None]
    c = np.arange(2)[None, None, :]
    return (((7 * t + 3 * i + 5 * c + k) % 11 - 5) * 0.1).astype(np.float32)


def run(env, steps):
    obs = env.observations()
    for t in range(steps):
        obs, _, _ = env.step(fixed_actions(t, env.num_formations, env.num_robots))
    return obs


def test_reset_and_step_shapes_and_dtypes():
    env = formation.FormationEnv(num_formations=B, seed=3)
    assert (env.num_formations, env.num_robots, env.observation_dim) == (B, N, O)
    obs = env.reset()
    assert obs.shape == (B, N, O) and obs.dtype == np.float32
    obs, rew, end = env.step(np.zeros((B, N, 2), np.float32))
    assert obs.shape == (B, N, O) and obs.dtype == np.float32
    assert rew.shape == (B, N) and rew.dtype == np.float32
    assert end.shape == (B,) and end.dtype == np.bool_
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew)) and not end.any()


def test_outputs_are_read_only_views_of_the_env():
    env = formation.FormationEnv(num_formations=B, seed=3)
    obs = env.reset()
    assert not obs.flags.writeable and obs.base is env
    # The SoA layout obs[(i * O + f) * B + k] as [B, N, O].
    assert obs.strides == (4, O * B * 4, B * 4)
    assert np.shares_memory(obs, env.observations())
    with pytest.raises(ValueError):
        obs[0, 0, 0] = 1.0
    _, rew, end = env.step(fixed_actions(0))
    before = rew.copy()
    _, rew2, end2 = env.step(fixed_actions(1))
    # The rewards live in one buffer: the first array object now shows the second step's.
    assert np.shares_memory(rew, rew2) and np.shares_memory(end, end2)
    assert np.array_equal(rew, rew2) and not np.array_equal(rew, before)
    # An observation array stays valid through one more step (the batch rotates three buffers).
    obs, _, _ = env.step(fixed_actions(2))
    kept = obs.copy()
    later, _, _ = env.step(fixed_actions(3))
    assert np.array_equal(obs, kept) and not np.shares_memory(obs, later)
    # A view keeps the env alive.
    del env
    assert np.all(np.isfinite(rew))


def test_actions_of_any_strides_and_bad_shape():
    a = fixed_actions(0)
    fortran = np.asfortranarray(a)
    strided = np.zeros((B, N, 4), np.float32)[:, :, ::2]
    strided[...] = a
    results = []
    for actions in (a, fortran, strided, a.astype(np.float64)):
        env = formation.FormationEnv(num_formations=B, seed=3)
        results.append(np.array(env.step(actions)[0]))
    for r in results[1:]:
        assert np.array_equal(r.view(np.uint32), results[0].view(np.uint32))
    env = formation.FormationEnv(num_formations=B, seed=3)
    with pytest.raises(ValueError, match=r"actions: shape \[5, 4, 3\], expected \[5, 4, 2\]"):
        env.step(np.zeros((B, N, 3), np.float32))


def test_params_are_the_env_schema():
    env = formation.FormationEnv(num_formations=2, robots=3, offsets=[(1, 0), (-1, 0), (0, 1)],
                                 informed=[0], initial_min_distance=0.6, gate=True)
    assert env.num_robots == 3 and env.observation_dim == 10
    assert env.params["initial-min-distance"] == "0.6"
    assert env.params["gate"] == "true"
    assert env.params["offsets"] == "[1.0, 0.0, -1.0, 0.0, 0.0, 1.0]"


def test_bad_key_and_bad_value_raise_the_env_message():
    with pytest.raises(ValueError, match=r"^FormationEnv: robots = '65' is invalid; valid: \[2, 64\]$"):
        formation.FormationEnv(num_formations=2, robots=65)
    with pytest.raises(ValueError, match=r"unknown environment key 'no-such-key'"):
        formation.FormationEnv(num_formations=2, no_such_key=1)
    with pytest.raises(ValueError, match=r"graph = 'hexagon' is invalid; valid: "):
        formation.FormationEnv(num_formations=2, graph="hexagon")
    with pytest.raises(ValueError, match=r"dt = '0.0' is invalid; valid: \(0, 10\]"):
        formation.FormationEnv(num_formations=2, dt=0.0)
    with pytest.raises(ValueError, match=r"num_formations: 0 is outside"):
        formation.FormationEnv(num_formations=0)


def test_same_bits_for_any_thread_count():
    one = run(formation.FormationEnv(num_formations=B, seed=11, threads=1), 100)
    two = run(formation.FormationEnv(num_formations=B, seed=11, threads=2), 100)
    assert np.array_equal(np.array(one).view(np.uint32), np.array(two).view(np.uint32))
    other = run(formation.FormationEnv(num_formations=B, seed=12, threads=1), 100)
    assert not np.array_equal(np.array(one), np.array(other))


def helper(tmp_path, *extra):
    exe = os.environ.get("FORMATION_BITS_HELPER")
    if not exe:
        pytest.skip("FORMATION_BITS_HELPER not set (ctest sets it)")
    obs_path = tmp_path / "obs.f32"
    subprocess.run([exe, str(B), "11", "100", str(obs_path), *map(str, extra)], check=True)
    raw = np.fromfile(obs_path, dtype=np.float32)
    return raw.reshape(N, O, B).transpose(2, 0, 1)  # obs[(i * O + f) * B + k] -> [B, N, O]


def test_same_bits_as_cpp(tmp_path):
    cpp = helper(tmp_path)
    py = run(formation.FormationEnv(num_formations=B, seed=11, threads=2), 100)
    assert np.array_equal(np.array(py).view(np.uint32), np.ascontiguousarray(cpp).view(np.uint32))


def test_actor_acts_as_the_robots(tmp_path):
    cpp_obs = helper(tmp_path, tmp_path / "actor.bin", tmp_path / "actions.f32")
    expected = np.fromfile(tmp_path / "actions.f32", dtype=np.float32).reshape(B, N, 2)
    actor = formation.Actor(str(tmp_path / "actor.bin"))
    assert (actor.num_robots, actor.observation_dim) == (N, O)
    env = formation.FormationEnv(num_formations=B, seed=11)
    obs = run(env, 100)
    batched = actor.act(obs)  # the env's strided view, as is
    assert batched.shape == (B, N, 2) and batched.dtype == np.float32
    assert np.array_equal(batched.view(np.uint32), expected.view(np.uint32))
    single = actor.act(np.ascontiguousarray(cpp_obs[2]))
    assert np.array_equal(single.view(np.uint32), expected[2].view(np.uint32))
    with pytest.raises(ValueError, match=r"obs: expected shape \[4, 12\]"):
        actor.act(np.zeros((N, O + 1), np.float32))
    with pytest.raises(ValueError, match="nope.bin"):
        formation.Actor(str(tmp_path / "nope.bin"))


def test_analytic_controller_reaches_the_formation():
    env = formation.FormationEnv(num_formations=4, seed=5)
    env.reset()
    first = np.linalg.norm(env.observations()[:, :, 0:2], axis=2).mean()  # features 0, 1: p_d - h
    for _ in range(99):  # the last step of the 100-step episode comes with a reset
        obs, _, end = env.step(env.analytic_actions())
        assert not end.any()
    error = np.linalg.norm(obs[:, :, 0:2], axis=2).mean()
    assert error < 0.05 * first


def test_read_run(tmp_path):
    (tmp_path / "metrics.jsonl").write_text(
        '{"iteration": 1, "return": -3.5, "phase": "warmup"}\n'
        '{"iteration": 2, "return": -2.0, "critic_loss": 0.25, "phase": "train"}\n'
        '{"iteration": 3, "ret')  # torn: being written
    run_metrics = formation.read_run(str(tmp_path))
    assert np.array_equal(run_metrics["iteration"], [1, 2])  # the torn line left out
    assert run_metrics["return"].dtype == np.float64
    assert np.isnan(run_metrics["critic_loss"][0]) and run_metrics["critic_loss"][1] == 0.25
    assert list(run_metrics["phase"]) == ["warmup", "train"]
