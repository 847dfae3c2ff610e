"""The actor/critic layers: low-precision gradients leave the forward exact."""
import pytest
import torch

from lunar_exp.rl.models import Linear, set_grad_dtype


def _grads(layers, x):
    for p in layers.parameters():
        p.grad = None
    y = layers(x)
    (y ** 2).mean().backward()
    return y.detach(), [p.grad.clone() for p in layers.parameters()]


def test_bf16_gradients_keep_the_forward_and_approximate_the_gradient():
    torch.manual_seed(0)
    net = torch.nn.Sequential(Linear(48, 256), torch.nn.ELU(), Linear(256, 12))
    x = torch.randn(512, 48)
    y32, g32 = _grads(net, x)
    set_grad_dtype(net, torch.bfloat16)
    y16, g16 = _grads(net, x)
    assert torch.equal(y16, y32)                          # forward untouched: exact losses
    for a, b in zip(g16, g32):
        assert a.dtype == torch.float32
        assert a.ndim == 1 or not torch.equal(a, b)       # weights: really the bf16 path
        assert (a - b).norm() / b.norm() < 2e-2


def test_bf16_gradients_only_while_training_with_grad():
    layer = Linear(8, 4)
    set_grad_dtype(layer, torch.bfloat16)
    x = torch.randn(3, 8, requires_grad=True)
    assert layer(x).grad_fn.__class__.__name__ != "AddmmBackward0"
    layer.eval()                                          # export and evaluation: plain linear
    assert layer(x).grad_fn.__class__.__name__ == "AddmmBackward0"
    torch.jit.trace(layer, torch.zeros(2, 8))


@pytest.mark.parametrize("name", ["float32", "bfloat16"])
def test_grad_dtype_choice_resolves(name):
    from lunar_exp.rl.ppo import resolve_grad_dtype
    want = {"float32": None, "bfloat16": torch.bfloat16}[name]
    assert resolve_grad_dtype(name, torch.device("cpu")) is want
    assert resolve_grad_dtype("auto", torch.device("cuda")) is None


def test_bf16_gradients_without_bias():
    layer = Linear(8, 4, bias=False)
    set_grad_dtype(layer, torch.bfloat16)
    layer(torch.randn(5, 8)).sum().backward()
    assert layer.weight.grad is not None and layer.weight.grad.dtype == torch.float32


def test_normalizer_follows_its_statistics_through_update_and_load():
    from lunar_exp.rl.models import ObsNormalizer

    x = torch.randn(64, 5) * 3 + 2
    a, b = ObsNormalizer(5), ObsNormalizer(5)
    assert torch.equal(a(x), x)                          # no data yet: identity
    a.update(x)
    want = ((x - x.mean(0)) / x.std(0, unbiased=False)).clamp(-10, 10)
    torch.testing.assert_close(a(x), want, rtol=1e-4, atol=1e-4)
    a.update(x * 2)                                      # new statistics, new output
    assert not torch.allclose(a(x), want, atol=1e-2)
    b(x)
    b.load_state_dict(a.state_dict())                    # loaded statistics are used at once
    torch.testing.assert_close(b(x), a(x))
