"""policies.her: HER "future" relabelling and reward recomputation."""

import numpy as np
import pytest

from policies.her import HERReplayBuffer, future_p_from_k, sample_her_indices


def _encoded_episodes(n: int, T: int, offset: int = 0):
    """Achieved goals encode (episode, step): ag[e, t] = [e, t]."""
    e = np.arange(offset, offset + n, dtype=np.float32)[:, None, None]
    t = np.arange(T + 1, dtype=np.float32)[None, :, None]
    ag = np.concatenate([np.broadcast_to(e, (n, T + 1, 1)), np.broadcast_to(t, (n, T + 1, 1))], -1)
    obs = ag.copy()
    g = np.full((n, T, 2), -1.0, np.float32)  # the original goal, recognisable
    actions = np.zeros((n, T, 1), np.float32)
    return obs, ag, g, actions


def test_future_p():
    assert future_p_from_k(4) == pytest.approx(0.8)
    assert future_p_from_k(0) == 0.0


def test_index_sampling_bounds():
    rng = np.random.default_rng(0)
    lengths = np.array([10, 3, 1, 7])
    ep, t, her, tf = sample_her_indices(lengths, 4, 20000, 0.8, rng)
    L = lengths[ep]
    assert np.all((t >= 0) & (t < L))
    assert np.all((tf >= t + 1) & (tf <= L))
    assert her.mean() == pytest.approx(0.8, abs=0.02)
    # every future step is reachable, including the last one
    sel = (ep == 0) & (t == 0) & her
    assert set(tf[sel]) == set(range(1, 11))


def test_relabelled_goals_come_from_same_episode_at_or_after_t():
    T = 10
    buf = HERReplayBuffer(2, 2, 1, T, size_in_transitions=5 * T, future_p=0.8, seed=1)
    buf.store_episodes(*_encoded_episodes(5, T), lengths=np.array([10, 10, 4, 10, 1]))
    seen = []

    def reward_fn(ag_next, g, info):
        assert info == {}
        seen.append((ag_next.copy(), g.copy()))
        return -(np.linalg.norm(ag_next - g, axis=-1) > 0.5).astype(np.float32)

    b = buf.sample(4096, reward_fn)
    ep_of_obs, t_of_obs = b["obs"][:, 0], b["obs"][:, 1]
    relabelled = b["g"][:, 0] >= 0
    assert relabelled.mean() == pytest.approx(0.8, abs=0.03)
    # same episode, step strictly after t (achieved after the transition t -> t+1)
    assert np.all(b["g"][relabelled, 0] == ep_of_obs[relabelled])
    assert np.all(b["g"][relabelled, 1] >= t_of_obs[relabelled] + 1)
    assert np.all(b["g"][~relabelled] == -1.0)
    # next observation and achieved goal follow the observation
    assert np.all(b["obs_next"][:, 1] == t_of_obs + 1)
    assert np.all(b["ag_next"] == b["obs_next"])
    # steps never exceed the episode's length
    lengths = np.array([10, 10, 4, 10, 1])
    assert np.all(b["g"][relabelled, 1] <= lengths[ep_of_obs[relabelled].astype(int)])
    assert np.all(t_of_obs < lengths[ep_of_obs.astype(int)])


def test_rewards_are_recomputed_with_compute_reward():
    T = 10
    buf = HERReplayBuffer(2, 2, 1, T, size_in_transitions=100, future_p=0.8, seed=2)
    buf.store_episodes(*_encoded_episodes(3, T))
    calls = []

    def reward_fn(ag_next, g, info):  # vectorised over the batch
        calls.append(ag_next.shape)
        return -(np.abs(ag_next - g).sum(-1) > 0).astype(np.float32)

    b = buf.sample(512, reward_fn)
    assert calls == [(512, 2)]
    expected = -(np.abs(b["ag_next"] - b["g"]).sum(-1) > 0).astype(np.float32)
    np.testing.assert_array_equal(b["rewards"], expected)
    assert (b["rewards"] == 0).any() and (b["rewards"] == -1).any()  # t' = t+1 gives reward 0


def test_ring_buffer_overwrites_oldest_and_state_round_trip():
    T = 4
    buf = HERReplayBuffer(2, 2, 1, T, size_in_transitions=3 * T, seed=3)
    assert buf.capacity == 3
    buf.store_episodes(*_encoded_episodes(2, T, offset=0))
    buf.store_episodes(*_encoded_episodes(2, T, offset=2))
    assert buf.n_episodes == 3 and len(buf) == 3 * T
    assert sorted(buf.ag[:, 0, 0].tolist()) == [1.0, 2.0, 3.0]  # episode 0 overwritten
    other = HERReplayBuffer(2, 2, 1, T, size_in_transitions=3 * T, seed=99)
    other.load_state_dict(buf.state_dict())
    f = lambda a, g, i: np.zeros(len(a), np.float32)  # noqa: E731
    b1, b2 = buf.sample(64, f), other.sample(64, f)
    for k in b1:
        np.testing.assert_array_equal(b1[k], b2[k])
    with pytest.raises(ValueError, match="lengths"):
        buf.store_episodes(*_encoded_episodes(1, T), lengths=np.array([T + 1]))


@pytest.mark.parametrize("per_save", [[2, 1, 3, 2, 4], [1, 1, 1, 1, 1, 1, 1], [9, 2]])
def test_deltas_loaded_in_order_rebuild_a_wrapped_buffer(per_save):
    """A checkpoint saves only the episodes stored since the last one; the deltas still in
    the buffer (:func:`_prune_chain`), loaded in order into a fresh buffer, rebuild it exactly,
    after the ring has wrapped and when one save holds more episodes than the buffer."""
    from policies.checkpoint import _prune_chain

    T, cap = 3, 5
    buf = HERReplayBuffer(2, 2, 1, T, size_in_transitions=cap * T, seed=1)
    chain, saved, offset = [], 0, 0
    for n in per_save:
        buf.store_episodes(*_encoded_episodes(n, T, offset), lengths=np.arange(n) % T + 1)
        offset += n
        buf.sample(4, lambda a, g, i: np.zeros(len(a), np.float32))  # moves the buffer's RNG
        new = min(buf.stored - saved, buf.n_episodes)
        chain = _prune_chain(chain, cap - new) + [(buf.state_dict(last=new), new)]
        saved = buf.stored
    assert sum(n for _, n in chain[1:]) < cap  # the oldest kept file still holds a live slot
    other = HERReplayBuffer(2, 2, 1, T, size_in_transitions=cap * T, seed=99)
    for sd, _ in chain:
        other.load_state_dict(sd)
    for k in ("obs", "ag", "g", "actions", "lengths"):
        np.testing.assert_array_equal(getattr(other, k)[: buf.n_episodes], getattr(buf, k)[: buf.n_episodes])
    assert (other.n_episodes, other.next_idx, other.stored) == (buf.n_episodes, buf.next_idx, buf.stored)
    f = lambda a, g, i: np.zeros(len(a), np.float32)  # noqa: E731
    b1, b2 = buf.sample(32, f), other.sample(32, f)
    for k in b1:
        np.testing.assert_array_equal(b1[k], b2[k])
    # the newest episodes (offset - 1 back) sit in the rebuilt buffer
    assert set(other.ag[: other.n_episodes, 0, 0].tolist()) == set(range(offset - buf.n_episodes, offset))


def test_load_refuses_another_capacity():
    T = 2
    a = HERReplayBuffer(2, 2, 1, T, size_in_transitions=4 * T)
    a.store_episodes(*_encoded_episodes(3, T))
    with pytest.raises(ValueError, match="capacity: saved 4 episodes, expected 6"):
        HERReplayBuffer(2, 2, 1, T, size_in_transitions=6 * T).load_state_dict(a.state_dict())


def test_energy_priority_replays_the_episodes_where_the_object_rises():
    from policies.her import EnergyPriority, trajectory_energy

    T, n = 10, 20
    ag = np.zeros((n, T + 1, 3), np.float32)
    ag[0, 5:, 2] = 0.1  # one episode lifts the object by 10 cm at step 5
    ag[1, :, 0] = np.linspace(0, 0.05, T + 1)  # one pushes it slowly
    lengths = np.full(n, T)
    e = trajectory_energy(ag, lengths, 2, 0.04, 0.5)
    assert e[0] > e[1] > 0 and np.all(e[2:] == 0)
    assert trajectory_energy(ag, np.full(n, 4), 2, 0.04, 0.5)[0] == 0  # the lift came after step 4
    reward = lambda a, g, info: np.zeros(len(a))  # noqa: E731
    buf = HERReplayBuffer(3, 3, 1, T, 1000, 0.8, seed=0, energy=EnergyPriority(2, 0.04))
    buf.store_episodes(np.zeros((n, T + 1, 3), np.float32), ag, np.zeros((n, T, 3), np.float32),
                       np.zeros((n, T, 1), np.float32))
    picks = np.concatenate([buf.sample(256, reward)["ag_next"][:, 2] for _ in range(8)])
    lifted_share = np.mean(picks > 0.05)  # transitions of the lifting episode after its lift
    assert lifted_share > 0.2  # uniform replay: 1/20 of the episodes x 1/2 of their steps = 0.025
    plain = HERReplayBuffer(3, 3, 1, T, 1000, 0.8, seed=0)
    plain.store_episodes(np.zeros((n, T + 1, 3), np.float32), ag, np.zeros((n, T, 3), np.float32),
                         np.zeros((n, T, 1), np.float32))
    uniform_share = np.mean(np.concatenate([plain.sample(256, reward)["ag_next"][:, 2] for _ in range(8)]) > 0.05)
    assert uniform_share < 0.06
    restored = HERReplayBuffer(3, 3, 1, T, 1000, 0.8, seed=0, energy=EnergyPriority(2, 0.04))
    restored.load_state_dict(buf.state_dict())
    np.testing.assert_array_equal(restored.priority, buf.priority)  # recomputed on load


def test_energy_priority_needs_an_env_with_an_object(tmp_path):
    from policies.config import TrainConfig
    from policies.train import train

    cfg = TrainConfig.from_dict(dict(env_id="policies.toy_env:PointGoal-v0", epochs=1, cycles=1, rollouts_per_worker=1,
                                     envs_per_worker=1, n_batches=1, batch_size=8, test_episodes=1, buffer_size=200,
                                     hidden=[8], progress=False, tensorboard=False, threads=1,
                                     replay_priority="energy"))
    with pytest.raises(ValueError, match="replay_priority"):
        train(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()
