import numpy as np
import pytest
import torch

from navga3c.ga3c.config import TrainConfig
from navga3c.model.aux_tasks import AUX_TASKS
from navga3c.model.losses import LossConfig, Targets, gae_advantages, navga3c_loss, nstep_returns, vtrace
from navga3c.model.network import NavGA3CNet
from navga3c.model.optim import GA3CRMSprop, make_optimizer
from navga3c.model.presets import PRESETS

T, B, SIZE = 3, 2, 40
UPDATES, LR = 150, 5e-4


def inputs(steps: int = T, batch: int = B, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    rgb = torch.randint(0, 256, (steps, batch, SIZE, SIZE, 3), dtype=torch.uint8, generator=g)
    prev_reward = torch.rand(steps, batch, 1, generator=g)
    velocity = torch.rand(steps, batch, 2, generator=g)
    prev_action = torch.nn.functional.one_hot(torch.randint(0, 21, (steps, batch), generator=g), 21).float()
    return rgb, prev_reward, velocity, prev_action, torch.zeros(steps, batch, 0)


def targets(steps: int = T, batch: int = B, seed: int = 0) -> Targets:
    g = torch.Generator().manual_seed(seed)
    return Targets(
        actions=torch.randint(0, 21, (steps, batch), generator=g),
        rewards=torch.rand(steps, batch, generator=g),
        bootstrap=torch.rand(batch, generator=g),
        mask=torch.ones(steps, batch),
        labels={
            "d1": (depth := torch.randint(0, 8, (steps, batch, 64), generator=g)),
            "d2": depth,
            "p": torch.randint(0, 256, (steps, batch, 1), generator=g),
        },
    )


@pytest.mark.parametrize("name", list(PRESETS))
def test_output_shapes_for_every_preset(name: str):
    aux = PRESETS[name]
    net = NavGA3CNet(SIZE, SIZE, aux=aux)
    out, state = net(*inputs(), net.initial_state(B))
    assert out.logits.shape == (T, B, 21) and out.value.shape == (T, B)
    assert set(out.aux) == set(aux) and all(hasattr(net, name) == (name in aux) for name in AUX_TASKS)
    shapes = {"d1": (T, B, 64, 8), "d2": (T, B, 64, 8), "p": (T, B, 1, 256)}
    assert {name: tuple(logits.shape) for name, logits in out.aux.items()} == {name: shapes[name] for name in aux}
    assert [s.shape for s in state] == [(B, 64), (B, 64), (B, 256), (B, 256)]
    quiet, _ = net(*inputs(), net.initial_state(B), with_aux=False)
    assert quiet.aux == {}
    torch.testing.assert_close(quiet.logits, out.logits)


def test_table_one_betas():
    assert PRESETS["d1d2"] == {"d1": 10, "d2": 5}
    assert PRESETS["d1p"] == {"d1": 10, "p": 5}
    assert PRESETS["d2p"] == {"d2": 1, "p": 1}
    assert PRESETS["d1d2p"] == {"d1": 10, "d2": 3.33, "p": 3.33}


def _grads(net: NavGA3CNet, loss: torch.Tensor) -> dict[str, bool]:
    net.zero_grad(set_to_none=True)
    loss.backward()
    return {n: p.grad is not None and bool(p.grad.abs().sum() > 0) for n, p in net.named_parameters()}


def _prefixes(grads: dict[str, bool]) -> set[str]:
    return {name.split(".")[0] for name, has in grads.items() if has}


def test_gradients_reach_exactly_the_enabled_heads():
    torch.manual_seed(0)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["d1d2p"])
    config = LossConfig()
    out, _ = net(*inputs(), net.initial_state(B))
    _, parts = navga3c_loss(out, targets(), PRESETS["d1d2p"], config)
    assert {"d1_loss", "d2_loss", "p_loss", "d1_accuracy", "policy_loss"} <= set(parts)
    ce = torch.nn.functional.cross_entropy
    t = targets()
    # D1 sits on the encoder: its loss trains the encoder and the D1 head only.
    out, _ = net(*inputs(), net.initial_state(B))
    assert _prefixes(_grads(net, ce(out.aux["d1"].flatten(0, 2), t.labels["d1"].flatten()))) == {"conv", "fc", "d1"}
    # D2 and P sit on LSTM2: they also train both LSTMs, never the policy, value or the other heads.
    out, _ = net(*inputs(), net.initial_state(B))
    for name in ("d2", "p"):
        out, _ = net(*inputs(), net.initial_state(B))
        loss = ce(out.aux[name].flatten(0, 2), t.labels[name].flatten())
        assert _prefixes(_grads(net, loss)) == {"conv", "fc", "lstm1", "lstm2", name}
    # The A3C part alone trains everything but the auxiliary heads.
    out, _ = net(*inputs(), net.initial_state(B))
    a3c, _ = navga3c_loss(out._replace(aux={}), t, {}, config)
    assert _prefixes(_grads(net, a3c)) == {"conv", "fc", "lstm1", "lstm2", "policy", "value"}
    # Without heads (preset none) the whole loss touches no auxiliary parameter, as there is none.
    bare = NavGA3CNet(SIZE, SIZE, aux=PRESETS["none"])
    out, _ = bare(*inputs(), bare.initial_state(B))
    loss, _ = navga3c_loss(out, t, {}, config)
    assert _prefixes(_grads(bare, loss)) == {"conv", "fc", "lstm1", "lstm2", "policy", "value"}


def test_unrolling_at_once_equals_stepping_with_the_carried_state():
    torch.manual_seed(1)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["d2p"])
    x = inputs(steps=4, batch=2)
    whole, final = net(*x, net.initial_state(2))
    state = net.initial_state(2)
    for t in range(4):
        step, state = net(*(v[t : t + 1] for v in x), state)
        torch.testing.assert_close(step.logits[0], whole.logits[t])
        torch.testing.assert_close(step.aux["p"][0], whole.aux["p"][t])
    for a, b in zip(state, final, strict=True):
        torch.testing.assert_close(a, b)


def test_nstep_returns_by_hand():
    rewards = torch.tensor([[1.0, 1.0], [2.0, 7.0], [3.0, 9.0]])
    mask = torch.tensor([[1.0, 1.0], [1.0, 0.0], [1.0, 0.0]])  # column 1 is a rollout of one step
    bootstrap = torch.tensor([4.0, 10.0])
    returns = nstep_returns(rewards, bootstrap, mask, gamma=0.5)
    # column 0: R2 = 3 + .5·4 = 5, R1 = 2 + .5·5 = 4.5, R0 = 1 + .5·4.5 = 3.25; column 1: R0 = 1 + .5·10 = 6
    torch.testing.assert_close(returns[:, 0], torch.tensor([3.25, 4.5, 5.0]))
    assert returns[0, 1].item() == pytest.approx(6.0)


def test_gae_by_hand_and_at_its_limits():
    rewards = torch.tensor([[1.0, 1.0], [2.0, 7.0], [3.0, 9.0]])
    mask = torch.tensor([[1.0, 1.0], [1.0, 0.0], [1.0, 0.0]])
    bootstrap, values = torch.tensor([4.0, 10.0]), torch.tensor([[1.0, 2.0], [0.5, 5.0], [2.0, 5.0]])
    one = gae_advantages(rewards, values, bootstrap, mask, gamma=0.5, lam=1.0)
    torch.testing.assert_close(one * mask, (nstep_returns(rewards, bootstrap, mask, 0.5) - values) * mask)
    td = gae_advantages(rewards, values, bootstrap, mask, gamma=0.5, lam=0.0)
    # δ: column 0: 1 + .5·.5 − 1 = .25, 2 + .5·2 − .5 = 2.5, 3 + .5·4 − 2 = 3; column 1: 1 + .5·10 − 2 = 4
    torch.testing.assert_close(td[:, 0], torch.tensor([0.25, 2.5, 3.0]))
    assert td[0, 1].item() == pytest.approx(4.0)
    half = gae_advantages(rewards, values, bootstrap, mask, gamma=0.5, lam=0.5)
    assert half[0, 0].item() == pytest.approx(0.25 + 0.25 * (2.5 + 0.25 * 3.0))


def test_gae_lambda_one_is_the_a3c_loss():
    torch.manual_seed(4)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["d2p"])
    out, _ = net(*inputs(), net.initial_state(B))
    t = targets()
    a3c, _ = navga3c_loss(out, t, PRESETS["d2p"], LossConfig())
    gae, _ = navga3c_loss(out, t, PRESETS["d2p"], LossConfig(gae_lambda=0.999999))
    torch.testing.assert_close(a3c, gae, rtol=1e-4, atol=1e-4)


def test_vtrace_by_hand_and_without_lag_the_a3c_loss():
    rewards = torch.tensor([[1.0, 1.0], [2.0, 7.0], [3.0, 9.0]])
    mask = torch.tensor([[1.0, 1.0], [1.0, 0.0], [1.0, 0.0]])
    bootstrap, values = torch.tensor([4.0, 10.0]), torch.tensor([[1.0, 2.0], [0.5, 5.0], [2.0, 5.0]])
    on_policy, advantage = vtrace(rewards, values, bootstrap, mask, 0.5, torch.ones(3, 2), 1.0, 1.0)
    returns = nstep_returns(rewards, bootstrap, mask, 0.5)
    torch.testing.assert_close(on_policy * mask, returns * mask)
    torch.testing.assert_close(advantage * mask, (returns - values) * mask)
    rhos = torch.tensor([[2.0, 0.5], [0.5, 1.0], [1.0, 1.0]])
    v, a = vtrace(rewards, values, bootstrap, mask, 0.5, rhos, 1.0, 1.0)
    # column 0, δ = ρ(r + γV' − V): δ2 = 1·(3 + 2 − 2) = 3, δ1 = .5·(2 + 1 − .5) = 1.25, δ0 = 1·(1 + .25 − 1) = .25
    # v2 = 2 + 3 = 5; v1 = .5 + 1.25 + .5·.5·3 = 2.5; v0 = 1 + .25 + .5·1·(2.5 − .5) = 2.25
    torch.testing.assert_close(v[:, 0], torch.tensor([2.25, 2.5, 5.0]))
    # advantages ρ(r + γ v' − V): a0 = 1·(1 + 1.25 − 1) = 1.25, a1 = .5·(2 + 2.5 − .5) = 2, a2 = 3 + 2 − 2 = 3
    torch.testing.assert_close(a[:, 0], torch.tensor([1.25, 2.0, 3.0]))
    # column 1, one real step: ρ = .5: v0 = 2 + .5·(1 + 5 − 2) = 4, a0 = .5·(1 + 5 − 2) = 2
    assert v[0, 1].item() == pytest.approx(4.0) and a[0, 1].item() == pytest.approx(2.0)
    torch.manual_seed(4)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["d2p"])
    out, _ = net(*inputs(), net.initial_state(B))
    t = targets()
    t.behaviour_probs = torch.softmax(out.logits, -1).detach().gather(-1, t.actions.unsqueeze(-1)).squeeze(-1)
    a3c, _ = navga3c_loss(out, t, PRESETS["d2p"], LossConfig())
    corrected, _ = navga3c_loss(out, t, PRESETS["d2p"], LossConfig(correction="vtrace"))
    torch.testing.assert_close(a3c, corrected, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="needs the acting policy's probabilities"):
        navga3c_loss(out, targets(), PRESETS["d2p"], LossConfig(correction="vtrace"))


def test_padding_does_not_change_the_loss_or_its_gradients():
    torch.manual_seed(2)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["d1d2p"])
    t = targets()
    t.mask[1:, 1] = 0  # rollout 1 has one real step
    x = inputs()

    def loss_and_grads(x, t):
        out, _ = net(*x, net.initial_state(B))
        loss, _ = navga3c_loss(out, t, PRESETS["d1d2p"], LossConfig())
        net.zero_grad()
        loss.backward()
        return loss.item(), [p.grad.clone() for p in net.parameters()]

    base_loss, base_grads = loss_and_grads(x, t)
    # Scramble every input and target on the padded steps.
    noisy_x = [v.clone() for v in x]
    for v in noisy_x:
        v[1:, 1] = v[1:, 1].flip(0) + (7 if v.dtype == torch.uint8 else 3.0)
    t.rewards[1:, 1] = 100.0
    t.actions[1:, 1] = 20 - t.actions[1:, 1]
    t.labels["d1"][1:, 1] = 7 - t.labels["d1"][1:, 1]  # d2's labels too: the same tensor
    t.labels["p"][1:, 1] = 255 - t.labels["p"][1:, 1]
    loss, grads = loss_and_grads(noisy_x, t)
    assert loss == pytest.approx(base_loss, rel=1e-6)
    for a, b in zip(grads, base_grads, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-7)


def test_policy_gradient_learns_a_contextual_bandit():
    """The right action is told by the image's colour; A3C with the optimiser and loss settings training
    uses by default must find it within seconds. (With PyTorch's RMSprop at GA3C's ε = 0.1 on averaged
    losses, the earlier default, it had not after 600 updates: docs/training.md.)"""
    config = TrainConfig()
    torch.manual_seed(3)
    rng = np.random.default_rng(3)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["d2p"])
    optimizer = make_optimizer(config.optimizer, net.parameters(), config.lr, config.rmsprop_alpha, config.rmsprop_eps)
    correct = {0: 3, 1: 17}  # red image → action 3, blue image → action 17
    batch = 32

    def contexts(n: int):
        colour = rng.integers(0, 2, n)
        rgb = np.zeros((1, n, SIZE, SIZE, 3), dtype=np.uint8)
        rgb[0, colour == 0, ..., 0] = 255
        rgb[0, colour == 1, ..., 2] = 255
        zeros = torch.zeros(1, n, 1), torch.zeros(1, n, 2), torch.zeros(1, n, 21), torch.zeros(1, n, 0)
        return colour, (torch.from_numpy(rgb), *zeros)

    for _ in range(UPDATES):
        colour, x = contexts(batch)
        out, _ = net(*x, net.initial_state(batch))
        actions = torch.distributions.Categorical(logits=out.logits[0]).sample()
        rewards = torch.tensor([float(a == correct[c]) for a, c in zip(actions.tolist(), colour, strict=True)])
        labels = {"d2": torch.zeros(1, batch, 64, dtype=torch.long), "p": torch.zeros(1, batch, 1, dtype=torch.long)}
        t = Targets(actions[None], rewards[None], torch.zeros(batch), torch.ones(1, batch), labels)
        loss, _ = navga3c_loss(out, t, PRESETS["d2p"], config.loss)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    colour, x = contexts(200)
    with torch.no_grad():
        out, _ = net(*x, net.initial_state(200))
    chosen = out.logits[0].argmax(-1).numpy()
    accuracy = np.mean([a == correct[c] for a, c in zip(chosen, colour, strict=True)])
    assert accuracy > 0.95


def test_ga3c_rmsprop_follows_tensorflows_formula():
    """ms ← α·ms + (1 − α)·g², θ ← θ − lr·g / √(ms + ε), ms starting at 1 (TensorFlow's RMSProp in GA3C)."""
    lr, alpha, eps = 0.01, 0.9, 0.1
    theta = torch.tensor([1.0, -2.0, 0.5], requires_grad=True)
    optimizer = GA3CRMSprop([theta], lr=lr, alpha=alpha, eps=eps)
    expected, mean_square = theta.detach().numpy().astype(np.float64), np.ones(3)
    for step in range(4):
        optimizer.zero_grad()
        loss = (theta**2).sum() * (step + 1)
        loss.backward()
        grad = 2 * (step + 1) * expected
        mean_square = alpha * mean_square + (1 - alpha) * grad**2
        expected = expected - lr * grad / np.sqrt(mean_square + eps)
        optimizer.step()
        np.testing.assert_allclose(theta.detach().numpy(), expected, rtol=1e-5)
    with pytest.raises(ValueError, match="unknown optimizer"):
        make_optimizer("adam", [theta], lr, alpha, eps)  # type: ignore[arg-type]


def test_summed_losses_are_the_mean_times_the_real_steps():
    torch.manual_seed(0)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["d2p"])
    steps, batch = 3, 2
    x = (torch.randint(0, 255, (steps, batch, SIZE, SIZE, 3), dtype=torch.uint8), torch.zeros(steps, batch, 1),
         torch.zeros(steps, batch, 2), torch.zeros(steps, batch, 21), torch.zeros(steps, batch, 0))  # fmt: skip
    mask = torch.tensor([[1.0, 1.0], [1.0, 1.0], [1.0, 0.0]])
    zeros = torch.zeros(steps, batch, 64, dtype=torch.long)
    labels = {"d2": zeros, "p": zeros[..., :1]}
    actions, rewards = torch.zeros(steps, batch, dtype=torch.long), torch.ones(steps, batch)
    t = Targets(actions, rewards, torch.zeros(batch), mask, labels)
    out, _ = net(*x, net.initial_state(batch))
    _, mean = navga3c_loss(out, t, PRESETS["d2p"], LossConfig(reduction="mean"))
    _, summed = navga3c_loss(out, t, PRESETS["d2p"], LossConfig(reduction="sum"))
    for part in ("policy_loss", "value_loss", "entropy", "d2_loss", "p_loss", "total_loss"):
        assert summed[part] == pytest.approx(5 * mean[part], rel=1e-5), part


def test_the_log_floor_is_log_pi_plus_eps_or_ga3cs_log_of_max_pi_eps():
    torch.manual_seed(0)
    net = NavGA3CNet(SIZE, SIZE, aux=PRESETS["none"])
    out, _ = net(*inputs(), net.initial_state(B))
    out.logits.data[0, 0] = torch.tensor([50.0] + [0.0] * 20)  # one policy with near-zero probabilities
    _, add = navga3c_loss(out, targets(), PRESETS["none"], LossConfig(log_epsilon=1e-3))
    _, floor = navga3c_loss(out, targets(), PRESETS["none"], LossConfig(log_epsilon=1e-3, log_floor="max"))
    assert floor["entropy"] != pytest.approx(add["entropy"])
    probs = torch.softmax(out.logits.detach(), -1)
    entropy = -(probs * torch.log(probs.clamp(min=1e-3))).sum(-1).mean()
    assert floor["entropy"] == pytest.approx(float(entropy), rel=1e-5)
