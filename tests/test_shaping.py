"""The training-only reward terms (agents/shaping.py): potential shaping and the action costs."""

import numpy as np
import pytest

from fault_aircraft_env.agents.training import load_hyperparams


def test_potential_shaping_adds_a_telescoping_term_and_keeps_crashes_absorbing():
    """Against a twin env flown with the same actions: each step's added reward is
    gamma * Phi(s') - Phi(s), with Phi = -k (0.3 |h_err| + 0.2 |V_err| + 0.2 |psi_err|) in
    observation units; so over an episode the discounted added rewards sum to
    gamma^T Phi(s_T) - Phi(s_0) at a time limit, and to -Phi(s_0) after a crash (Phi = 0)."""
    from fault_aircraft_env.agents.shaping import PotentialShapingVecEnv
    from fault_aircraft_env.agents.vec_env import make_sb3_vec_env
    from fault_aircraft_env.task import TaskConfig

    kw = {"episode_s": 2.0, "max_altitude_loss_m": 3.0}
    k, gamma = 2.0, 0.95

    def phi(o):
        return -k * (0.3 * abs(o[0]) + 0.2 * abs(o[1]) + 0.2 * abs(o[2]))

    plain, shaped = make_sb3_vec_env(2, kw), make_sb3_vec_env(2, kw)
    for v in (plain, shaped):
        v.seed(4)
    shaped = PotentialShapingVecEnv(shaped, k, gamma, TaskConfig.from_kwargs(kw))
    obs0 = plain.reset()
    np.testing.assert_array_equal(shaped.reset(), obs0)
    start = [phi(obs0[0]), phi(obs0[1])]
    action = np.zeros((2, 6), np.float32)
    action[1, 2] = 1.0  # env 1: full elevator one way, so it leaves the altitude band and terminates
    total, ended = np.zeros(2), [None, None]
    for t in range(60):
        o, r, d, info = plain.step(action)
        o2, r2, d2, _ = shaped.step(action)
        np.testing.assert_array_equal(o, o2)
        np.testing.assert_array_equal(d, d2)
        for i in range(2):
            if ended[i] is None:
                total[i] += gamma**t * (r2[i] - r[i])
                if d[i]:
                    truncated = info[i].get("TimeLimit.truncated", False)
                    last = phi(info[i]["terminal_observation"]) if truncated else 0.0
                    ended[i] = (truncated, gamma ** (t + 1) * last - start[i])
        if all(e is not None for e in ended):
            break
    assert ended[0][0] and not ended[1][0]  # env 0 reached its time limit, env 1 crashed
    np.testing.assert_allclose(total, [ended[0][1], ended[1][1]], rtol=1e-5, atol=1e-5)


def _twin_steps(plain, penalised, actions):
    """Step two twin vec envs with the same actions, asserting that their observations and dones
    agree; yields each action batch (float32), the reward the penalised one lost, and the dones."""
    for a in np.asarray(actions, dtype=np.float32):
        o, r, d, _ = plain.step(a)
        o2, r2, d2, _ = penalised.step(a)
        np.testing.assert_array_equal(o, o2)
        np.testing.assert_array_equal(d, d2)
        yield a, r - r2, d


def test_action_rate_penalty_subtracts_the_mean_action_change_from_zero_at_each_episode_start():
    """Against a twin env flown with the same random actions: each reward is the env's own
    minus c * mean_k |a_t,k - a_(t-1),k|, with a_(t-1) = 0 at the first step and again at the
    first step after an autoreset (episodes of 0.5 s = 10 steps); observations and dones agree."""
    from fault_aircraft_env.agents.shaping import ActionRatePenaltyVecEnv
    from fault_aircraft_env.agents.vec_env import make_sb3_vec_env

    kw = {"episode_s": 0.5}
    c = 0.7
    plain, penalised = make_sb3_vec_env(2, kw), make_sb3_vec_env(2, kw)
    for v in (plain, penalised):
        v.seed(1)
    penalised = ActionRatePenaltyVecEnv(penalised, c)
    np.testing.assert_array_equal(penalised.reset(), plain.reset())
    rng = np.random.default_rng(0)
    prev = np.zeros((2, 6))
    n_done = 0
    for a, cut, d in _twin_steps(plain, penalised, rng.uniform(-0.3, 0.3, (25, 2, 6))):
        np.testing.assert_allclose(cut, c * np.abs(a - prev).mean(axis=1), rtol=1e-6, atol=1e-6)
        prev = np.where(d[:, None], 0.0, a)
        n_done += int(d.sum())
    assert n_done == 4  # both envs ended twice, so the reset of a_(t-1) was exercised
    with pytest.raises(ValueError, match="action_rate_penalty = -1"):
        ActionRatePenaltyVecEnv(plain, -1)


@pytest.mark.parametrize("kind", ["residual_penalty", "trim_offset_penalty"])
def test_magnitude_penalties_subtract_the_mean_clipped_action_and_leave_the_flight_alone(kind):
    """Two envs flown with the same random actions, some past -1..1: residual envs on LQR for
    the residual penalty (the actions being corrections), plain envs for the trim-offset
    penalty (the actions being offsets from the trim). Each reward of the penalised one is the
    other's minus c * mean_k |clip(a_t,k, -1, 1)|, and the observations (so the flights) and
    dones agree, autoresets included (0.5 s episodes)."""
    from fault_aircraft_env.agents.residual import ResidualVecEnv
    from fault_aircraft_env.agents.shaping import ResidualPenaltyVecEnv, TrimOffsetPenaltyVecEnv
    from fault_aircraft_env.agents.vec_env import make_sb3_vec_env

    kw = {"episode_s": 0.5}
    c = 0.3

    def make():
        venv = make_sb3_vec_env(2, kw)
        return ResidualVecEnv(venv, "lqr", 0.1) if kind == "residual_penalty" else venv

    wrapper = {"residual_penalty": ResidualPenaltyVecEnv, "trim_offset_penalty": TrimOffsetPenaltyVecEnv}[kind]
    plain, penalised = make(), make()
    for v in (plain, penalised):
        v.seed(3)
    penalised = wrapper(penalised, c)
    np.testing.assert_array_equal(penalised.reset(), plain.reset())
    rng = np.random.default_rng(1)
    n_done = 0
    for a, cut, d in _twin_steps(plain, penalised, rng.uniform(-1.5, 1.5, (15, 2, 6))):
        np.testing.assert_allclose(cut, c * np.abs(np.clip(a, -1, 1)).mean(axis=1), rtol=1e-6, atol=1e-6)
        n_done += int(d.sum())
    assert n_done == 2  # both envs ended once and went on
    with pytest.raises(ValueError, match=f"{kind} = -1"):
        wrapper(plain, -1)


@pytest.mark.parametrize(
    ("kw", "why"),
    [
        ({"residual": "lqr", "lib": "sb3"}, "--residual lqr"),
        ({"env_kwargs": {"action_mode": "absolute"}}, "'absolute'"),
    ],
)
def test_the_yamls_trim_offset_penalty_is_a_plain_agents_and_others_train_without_it(tmp_path, kw, why):
    """sac.yml's trim-offset penalty charges a plain agent's offset from the trim. A residual
    run, or one commanding absolute deflections, trains without it, and its config.json says
    so (0.0 and a warning naming why); a plain run keeps the YAML's value. Given on the
    command line it stays refused (the bad-input cases above)."""
    from fault_aircraft_env.agents.training import resolve_settings

    c = load_hyperparams("sac")["trim_offset_penalty"]
    assert c > 0.0
    plain = resolve_settings("sac", log_dir=tmp_path)
    assert plain.reward_terms["trim_offset_penalty"] == plain.config.hyperparams["trim_offset_penalty"] == c
    assert plain.config.warnings == []
    other = resolve_settings("sac", log_dir=tmp_path, **kw)
    assert other.reward_terms["trim_offset_penalty"] == other.config.hyperparams["trim_offset_penalty"] == 0.0
    (trim,) = [w for w in other.config.warnings if "trim_offset_penalty" in w]
    assert why in trim
