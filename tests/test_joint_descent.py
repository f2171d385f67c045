"""``autoencoder.tune_solver = "joint"``: the Gram step with the layers above backpropagated by hand,
several networks in one batch (:mod:`caftrack.classifiers.autoencoder.joint_descent`). In exact
arithmetic it is autograd's descent; these tests hold it to that in float64 (to 1e-10), with and
without the first layer frozen, check that a batch of two is each network alone, and that in a
tracker the two classifiers' fine-tunings run as one batch with the same result as one by one."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from torch import nn

from caftrack import CAFTracker
from caftrack.classifiers.autoencoder.joint_descent import JointTuning, joint_descent
from encoder_samples import gray_network as _network
from encoder_samples import patches, samples

from synthetic import frames as synthetic_frames


def _max_difference(a: nn.Module, b: nn.Module) -> float:
    return max(float((p - q).abs().max()) for p, q in zip(a.state_dict().values(), b.state_dict().values()))


@pytest.mark.parametrize("frozen", [0, 1])
def test_the_joint_solver_is_autograds_descent_in_float64(frozen):
    """Ten iterations at the online rate and penalty, float64: every weight and bias of the joint
    and the autograd solver agree to 1e-10, and so does the loss."""
    x, y = samples(12, 60)
    net = _network().double()
    joint = copy.deepcopy(net)
    loss_a = net.fine_tune(x.double(), y.double(), 10, 1.0, 2e-3, frozen=frozen, solver="autograd")
    loss_j = joint.fine_tune(x.double(), y.double(), 10, 1.0, 2e-3, frozen=frozen, solver="joint")
    assert _max_difference(net, _network().double()) > 1e-3  # the descent moved the weights
    assert _max_difference(net, joint) < 1e-10
    assert abs(loss_a - loss_j) < 1e-12


def test_unbalanced_loss_and_zero_iterations():
    """``balanced=False`` weighs every sample alike in both solvers (float64, to 1e-10); zero
    iterations leave every weight as it was."""
    x, y = samples(12, 60)
    net = _network().double()
    joint = copy.deepcopy(net)
    net.fine_tune(x.double(), y.double(), 3, 1.0, 2e-3, balanced=False, solver="autograd")
    joint.fine_tune(x.double(), y.double(), 3, 1.0, 2e-3, balanced=False, solver="joint")
    assert _max_difference(net, joint) < 1e-10
    balanced = _network().double()
    balanced.fine_tune(x.double(), y.double(), 3, 1.0, 2e-3, solver="joint")
    assert _max_difference(balanced, joint) > 1e-4
    still = _network()
    still.fine_tune(x, y, 0, 1.0, 2e-3, solver="joint")
    assert _max_difference(still, _network()) == 0.0


def test_a_batch_of_two_networks_is_each_network_alone():
    """Two different networks on different samples of one shape, float32 and bfloat16: the batch
    gives each network the weights and the loss it gets alone: to float32's rounding (the batched
    products may sum in another order), in bfloat16 to one operand's rounding flipped (1e-4)."""
    x, y = samples(12, 60)
    x2 = patches(100, 72)
    y2 = torch.cat([torch.ones(20), torch.zeros(52)])
    for low in (False, True):
        a, b = _network(), _network()
        with torch.no_grad():
            b.head.weight.mul_(-1.0)
        alone_a, alone_b = copy.deepcopy(a), copy.deepcopy(b)
        losses = joint_descent([a, b], [x, x2], [y, y2], 5, 1.0, 2e-3, low)
        la = joint_descent([alone_a], [x], [y], 5, 1.0, 2e-3, low)[0]
        lb = joint_descent([alone_b], [x2], [y2], 5, 1.0, 2e-3, low)[0]
        tol = 1e-4 if low else 1e-6
        assert _max_difference(a, alone_a) < tol and _max_difference(b, alone_b) < tol
        assert abs(losses[0] - la) < tol and abs(losses[1] - lb) < tol
        assert _max_difference(a, _network()) > 1e-3  # the batch did move a
    with pytest.raises(ValueError, match="one shape"):
        joint_descent([_network(), _network()], [x, x[:10]], [y, y[:10]], 1, 1.0, 2e-3)


def test_in_bfloat16_the_joint_solver_stays_near_float32():
    """``low``: the encoder's products take bfloat16 operands; the weights leave float32's by more
    than float32's rounding and less than 0.01, the loss agrees to 0.5%, and with the gram solver's
    bfloat16 (autocast's activations) it agrees to 0.01 as well."""
    x, y = samples(21, 100)
    net, low, gram = _network(), _network(), _network()
    loss = net.fine_tune(x, y, 5, 1.0, 2e-3, solver="joint")
    loss_low = low.fine_tune(x, y, 5, 1.0, 2e-3, precision="bfloat16", solver="joint")
    gram.fine_tune(x, y, 5, 1.0, 2e-3, precision="bfloat16", solver="gram")
    assert 1e-5 < _max_difference(net, low) < 0.01
    assert abs(loss_low - loss) < 0.005 * loss
    assert _max_difference(low, gram) < 0.01


def test_after_a_joint_fine_tuning_the_forward_pass_uses_the_new_weights():
    """The descent reads the first layer's bfloat16 copy and changes the weights: the copies are
    forgotten, so ``confidence`` (every precision) is that of the new weights, as a fresh network
    with them computes it."""
    x, y = samples(21, 100)
    probe = patches(300, 50)
    net = _network()
    before = net.confidence(probe, "bfloat16")  # the bfloat16 copies exist now
    net.fine_tune(x, y, 5, 1.0, 2e-3, precision="bfloat16", solver="joint")
    fresh = copy.deepcopy(net)
    fresh.weights_changed()
    for precision in ("bfloat16", "float32"):
        assert torch.equal(net.confidence(probe, precision), fresh.confidence(probe, precision))
    assert float((net.confidence(probe, "bfloat16") - before).abs().max()) > 1e-2


def test_the_queue_runs_when_every_channel_has_asked():
    """:class:`JointTuning`: one request waits, the second runs both; a request of a channel already
    queued runs the queue first; flush runs a lone request; the result is the batch's."""
    x, y = samples(12, 60)
    q = JointTuning(("gray", "gradient"))
    a, b = _network(), _network()
    start = _network()
    q.submit("gray", a, x, y, 5, 1.0, 2e-3, False)
    assert _max_difference(a, start) == 0.0  # waiting for the gradient classifier
    q.submit("gradient", b, x, y, 5, 1.0, 2e-3, False)
    assert _max_difference(a, start) > 1e-3 and _max_difference(a, b) < 1e-6
    c = _network()
    q.submit("gray", c, x, y, 5, 1.0, 2e-3, False)
    q.submit("gray", a, x, y, 5, 1.0, 2e-3, False)  # the first gray request runs alone
    assert _max_difference(c, b) < 1e-6
    q.flush()
    assert _max_difference(a, b) > 1e-3  # a was fine-tuned twice
    d = _network()
    q.submit("gray", d, x, y, 5, 1.0, 2e-3, False)
    q.clear()  # a new target: the request of an old network is dropped
    q.flush()
    assert _max_difference(d, start) == 0.0


def test_a_failing_group_leaves_the_others_queued(monkeypatch):
    """Requests of two shapes form two groups; when the first group's descent raises, the second
    stays queued and runs at the next flush."""
    import caftrack.classifiers.autoencoder.joint_descent as jd

    x, y = samples(12, 60)
    q = JointTuning(("gray", "gradient", "third"))
    a, b = _network(), _network()
    q.submit("gray", a, x, y, 5, 1.0, 2e-3, False)
    q.submit("gradient", b, x[:50], y[:50], 5, 1.0, 2e-3, False)
    real = jd.joint_descent

    def failing(nets, *args):
        raise RuntimeError("boom")

    monkeypatch.setattr(jd, "joint_descent", failing)
    with pytest.raises(RuntimeError, match="boom"):
        q.flush()
    monkeypatch.setattr(jd, "joint_descent", real)
    q.flush()
    assert _max_difference(a, _network()) == 0.0  # its group was the one that failed: dropped
    assert _max_difference(b, _network()) > 1e-3  # still queued after the failure, run now


def test_in_a_tracker_both_classifiers_fine_tune_in_one_batch(monkeypatch):
    """On a synthetic video with fine-tuning on every frame, caf with the joint solver gives the
    boxes caf gives with each network's fine-tuning run alone by the same solver (batched and one
    by one agree to float32's rounding), and fine-tunes on the same frames; the batched tracker's
    descents take both networks at once, the other's one at a time."""
    import caftrack.classifiers.autoencoder.joint_descent as jd

    sizes: list[int] = []
    real = jd.joint_descent

    def counting(nets, *args, **kwargs):
        sizes.append(len(nets))
        return real(nets, *args, **kwargs)

    monkeypatch.setattr(jd, "joint_descent", counting)
    video = list(synthetic_frames(12))
    frames, truth = [f for f, _ in video], [b for _, b in video]
    settings = {"autoencoder.tune_solver": "joint", "update.threshold": 1.0, "autoencoder.init_iterations": 5,
                "particles.num_particles": 200}
    batched = CAFTracker(seed=0, **settings)
    alone = CAFTracker(seed=0, **settings)
    for tuning in alone._resources.values():
        tuning.tuning.channels = frozenset()  # complete at once: each request runs alone
    runs, batch_sizes = [], []
    for tr in (batched, alone):
        sizes.clear()
        tr.init(frames[0], tuple(truth[0]))
        runs.append([tr.update(f) for f in frames[1:]])
        batch_sizes.append(list(sizes))
    n_tuned = sum(r.info["updated"] for r in runs[0])
    assert batch_sizes[0] == [2] * (n_tuned + 1)  # the first frame's and every online fine-tuning
    assert batch_sizes[1] == [1] * (2 * n_tuned + 2)
    assert [r.info["updated"] for r in runs[0]] == [r.info["updated"] for r in runs[1]]
    assert sum(r.info["updated"] for r in runs[0]) >= 5
    boxes = [np.array([r.box for r in run]) for run in runs]
    assert np.abs(boxes[0] - boxes[1]).max() < 1e-3


def test_a_new_target_drops_what_an_interrupted_frame_left_queued():
    """A request left in a tracker's queue (a frame interrupted between the two classifiers'
    learning) is dropped when the tracker starts a new target: the old network is never trained."""
    video = list(synthetic_frames(3))
    tr = CAFTracker(seed=0, **{"autoencoder.tune_solver": "joint", "autoencoder.init_iterations": 2,
                               "particles.num_particles": 100})
    tr.init(video[0][0], video[0][1])
    (resources,) = tr._resources.values()
    stale = _network()
    x, y = samples(12, 60)
    resources.tuning.submit("gradient", stale, x, y, 5, 1.0, 2e-3, False)
    tr.init(video[0][0], video[0][1])
    tr.update(video[1][0])
    assert _max_difference(stale, _network()) == 0.0
