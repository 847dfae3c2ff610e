"""The actor/critic layers: mixed precision approximates float32 and computes one function in
collection, update and export; the normalizer follows its statistics."""
import pytest
import torch
from torchrl.modules import MLP

from lunar_exp.rl.models import Linear, resolve_matmul_dtype, set_matmul_dtype


def _net():
    torch.manual_seed(0)
    return MLP(in_features=48, out_features=12, num_cells=[256, 256],
               activation_class=torch.nn.ELU, layer_class=Linear)


def _grads(net, x):
    for p in net.parameters():
        p.grad = None
    y = net(x)
    (y ** 2).mean().backward()
    return y.detach(), [p.grad.clone() for p in net.parameters()]


def test_bf16_hidden_layers_approximate_float32():
    net, x = _net(), torch.randn(512, 48)
    y32, g32 = _grads(net, x)
    set_matmul_dtype(net, torch.bfloat16)
    layers = [m for m in net.modules() if isinstance(m, Linear)]
    assert [m.compute_dtype for m in layers] == [torch.bfloat16, torch.bfloat16, None]
    y16, g16 = _grads(net, x)
    assert y16.dtype == torch.float32 and not torch.equal(y16, y32)   # really the bf16 path
    assert (y16 - y32).norm() / y32.norm() < 2e-2
    for a, b in zip(g16, g32):
        assert a.dtype == torch.float32
        assert (a - b).norm() / b.norm() < 3e-2


def test_collection_and_update_compute_the_same_function():
    net, x = _net(), torch.randn(64, 48)
    set_matmul_dtype(net, torch.bfloat16)
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    for _ in range(2):
        with torch.no_grad():
            collected = net(x)                  # rounded weights cached between calls
        trained = net(x)                        # with grad: rounded afresh
        assert torch.equal(collected, trained.detach())
        trained.square().mean().backward()
        opt.step()                              # in place: the cache must notice
    with torch.no_grad():
        assert torch.equal(net(x), net(x))


def test_mixed_layers_trace_for_export():
    net = _net()
    set_matmul_dtype(net, torch.bfloat16)
    traced = torch.jit.trace(net.eval(), torch.zeros(2, 48))
    x = torch.randn(5, 48)
    with torch.no_grad():
        assert torch.equal(traced(x), net(x))


@pytest.mark.parametrize("name", ["float32", "bfloat16"])
def test_matmul_dtype_choice_resolves(name):
    want = {"float32": None, "bfloat16": torch.bfloat16}[name]
    assert resolve_matmul_dtype(name, "cpu") is want
    assert resolve_matmul_dtype("auto", "cuda") is None


def test_bf16_layer_without_bias():
    layer = Linear(8, 4, bias=False)
    layer.compute_dtype = torch.bfloat16
    layer(torch.randn(5, 8)).float().sum().backward()
    assert layer.weight.grad is not None and layer.weight.grad.dtype == torch.float32
    with torch.no_grad():
        assert layer(torch.randn(5, 8)).dtype == torch.bfloat16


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


def test_checkpoints_from_before_matmul_dtype_build_float32_networks():
    """checkpoint.upgrade gives an old checkpoint's config the value it was trained with."""
    from omegaconf import OmegaConf

    from lunar_exp.config import compose
    from lunar_exp.rl.checkpoint import upgrade
    from lunar_exp.rl.models import build_actor_critic, obs_size

    config = OmegaConf.to_container(compose([]), resolve=True)
    for dtype, want in (("bfloat16", torch.bfloat16), (None, None)):
        if dtype is None:
            del config["algo"]["matmul_dtype"]              # an old checkpoint's config
        else:
            config["algo"]["matmul_dtype"] = dtype
        ckpt = upgrade({"format": 2, "config": config})
        actor, critic, _ = build_actor_critic(OmegaConf.create(ckpt["config"]["algo"]), obs_size())
        hidden = [m.compute_dtype for net in (actor, critic) for m in net.modules()
                  if isinstance(m, Linear)]
        assert hidden == [want, want, None] * 2
