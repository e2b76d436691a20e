"""The default architecture of docs/nn.md in PyTorch (GanModelConfig defaults, x_dim 28), shared by
bench/torch_gan_step.py (GPU) and bench/torch_cpu_step.py (CPU): an encoder per network (conv 4x4
stride 2 pad 1 + leaky ReLU 0.2, channels 16, 32, 64, 64; flatten 2048; linear 64 + leaky), an MLP
of 3 x 256 (leaky) on [side, features]. Import after torch is known to be present."""
import torch.nn as nn

X_DIM, Z_DIM, FEAT, LAMBDA, CRITIC_STEPS = 28, 16, 64, 10.0, 5


def encoder():
    layers, c = [], 4
    for o in (16, 32, 64, 64):
        layers += [nn.Conv2d(c, o, 4, 2, 1), nn.LeakyReLU(0.2)]
        c = o
    return nn.Sequential(*layers, nn.Flatten(), nn.Linear(64 * 4 * 8, FEAT), nn.LeakyReLU(0.2))


def mlp(inp, out):
    return nn.Sequential(nn.Linear(inp, 256), nn.LeakyReLU(0.2), nn.Linear(256, 256), nn.LeakyReLU(0.2),
                         nn.Linear(256, 256), nn.LeakyReLU(0.2), nn.Linear(256, out))


class Cond(nn.Module):
    """A conditional network: its own encoder of tau, then the MLP on [side, features]."""

    def __init__(self, side, out):
        super().__init__()
        self.enc, self.mlp = encoder(), mlp(side + FEAT, out)
