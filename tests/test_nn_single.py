"""single_forward: one image as two copies (the CPU's fast convolutions) gives the batch-1 result."""

import torch

from heartkit.nn import HeartDeformNet, ModelConfig
from heartkit.nn.single import single_forward
from heartkit.nn.toy import toy_space


def test_same_output_as_batch_one():
    torch.manual_seed(0)
    space = toy_space(counts=(8, 12, 24))
    m = HeartDeformNet(ModelConfig(input_size=32, handle_counts=(8, 12, 24)), space, device="cpu").eval()
    x = torch.randn(1, 1, 32, 32, 32)
    with torch.no_grad():
        a = m(x, with_seg=False)
        b = single_forward(m, x, with_seg=False)
    assert len(a["blocks"]) == len(b["blocks"]) == 3
    for ba, bb in zip(a["blocks"], b["blocks"]):
        assert bb["S"].shape == ba["S"].shape and bb["V"].shape == ba["V"].shape
        torch.testing.assert_close(bb["S"], ba["S"], atol=1e-5, rtol=1e-4)
        torch.testing.assert_close(bb["V"], ba["V"], atol=1e-5, rtol=1e-4)
        assert bb["count"] == ba["count"]


def test_training_mode_and_batches_pass_through():
    calls = []

    class Echo(torch.nn.Module):
        def forward(self, x):
            calls.append(x.shape[0])
            return x

    e = Echo()
    x = torch.zeros(1, 3)
    assert single_forward(e, x).shape == (1, 3) and calls == [1]  # training mode: as given
    e.eval()
    assert single_forward(e, x).shape == (1, 3) and calls[-1] == 2  # eval: two copies, one result
    assert single_forward(e, torch.zeros(3, 3)).shape == (3, 3) and calls[-1] == 3
