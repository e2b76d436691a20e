#!/usr/bin/env python3
"""The training step and generator forward of bench/bench_nn.cpp in PyTorch on the CPU, for a
same-machine, same-run comparison with dgcs's CPU backend (docs/nn.md, "Threads and speed").

The architecture and step are those of bench/torch_gan_step.py (its GPU twin): the default of
docs/nn.md (GanModelConfig defaults, x_dim 28): an encoder per network (conv 4x4 stride 2 pad 1 +
leaky ReLU 0.2, channels 16, 32, 64, 64; flatten 2048; linear 64 + leaky), G: [z (16), f] -> 256 x3
(leaky) -> 28 (identity head), D: [x, f] -> 256 x3 (leaky) -> 1. One step: 5 critic updates (rows
and tau gathered, z ~ N(0, 1), G forward without grad, eps ~ U(0, 1), D's encoder once, D's MLP on
[real; fake] and at x^ with the same features, the gradient penalty by double backward, lambda 10,
Adam lr 1e-4, betas (0, 0.9)), then one generator update (-E D(G(z))). FP32, eager.
Generator forward: G(z, tau) without grad on one batch with a scene (tau) per seed, as
bench_nn's NnGeneratorForward; seeds/s = batch / time.
Threads: torch.set_num_threads(T) (intra-op) and set_num_interop_threads(1), for T in 1 and the
given count. Each timing is the median of `repeats` runs of `steps` steps (after 2 warm-up steps).
Prints one JSON line per (threads, batch, benchmark); skips with a message where torch is missing.
Usage: python3 bench/torch_cpu_step.py [threads, default: the CPU count] [batches, default 64,256]
                                       [steps, default 3] [repeats, default 3]
"""
import json
import os
import platform
import statistics
import sys
import time

try:
    import torch
except ImportError:
    print("torch_cpu_step.py: no torch here; skipped")
    sys.exit(0)

dev = torch.device("cpu")
from torch_gan_model import CRITIC_STEPS, LAMBDA, X_DIM, Z_DIM, Cond  # noqa: E402 (after the torch check)


def make(batch):
    torch.manual_seed(1)
    G, D = Cond(Z_DIM, X_DIM), Cond(X_DIM, 1)
    opt_g = torch.optim.Adam(G.parameters(), lr=1e-4, betas=(0.0, 0.9), eps=1e-8)
    opt_d = torch.optim.Adam(D.parameters(), lr=1e-4, betas=(0.0, 0.9), eps=1e-8)
    n_inst, n_rows = 64, 2048
    data = {
        "tau": torch.rand(n_inst, 4, 64, 128),
        "x": torch.rand(n_rows, X_DIM) * 2 - 1,
        "inst": torch.arange(n_rows) % n_inst,
    }
    return G, D, opt_g, opt_d, data


def train_step(batch, G, D, opt_g, opt_d, data):
    tau_all, x_all, inst_all = data["tau"], data["x"], data["inst"]
    n_rows = x_all.shape[0]
    d_params, g_params = list(D.parameters()), list(G.parameters())
    for _ in range(CRITIC_STEPS):
        rows = torch.randint(0, n_rows, (batch,))
        x_real, tau = x_all[rows], tau_all[inst_all[rows]]
        z = torch.randn(batch, Z_DIM)
        with torch.no_grad():
            x_fake = G.mlp(torch.cat([z, G.enc(tau)], 1))
        eps = torch.rand(batch, 1)
        f = D.enc(tau)
        out = D.mlp(torch.cat([torch.cat([x_real, x_fake], 0), torch.cat([f, f], 0)], 1))
        x_hat = (eps * x_real + (1 - eps) * x_fake).requires_grad_(True)
        d_hat = D.mlp(torch.cat([x_hat, f], 1))
        g, = torch.autograd.grad(d_hat.sum(), x_hat, create_graph=True)
        gp = ((g.norm(dim=1) - 1) ** 2).mean()
        loss_d = out[batch:].mean() - out[:batch].mean() + LAMBDA * gp
        opt_d.zero_grad(set_to_none=True)
        loss_d.backward(inputs=d_params)
        opt_d.step()
    rows = torch.randint(0, n_rows, (batch,))
    tau = tau_all[inst_all[rows]]
    z = torch.randn(batch, Z_DIM)
    x = G.mlp(torch.cat([z, G.enc(tau)], 1))
    loss_g = -D.mlp(torch.cat([x, D.enc(tau)], 1)).mean()
    opt_g.zero_grad(set_to_none=True)
    loss_g.backward(inputs=g_params)
    opt_g.step()
    return float(loss_d)


def timed(fn, steps, repeats):
    fn(), fn()  # warm-up: allocations, oneDNN primitives
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        times.append((time.perf_counter() - t0) / steps)
    return statistics.median(times), times


def main():
    threads = int(sys.argv[1]) if len(sys.argv) > 1 else (os.cpu_count() or 1)
    batches = [int(b) for b in sys.argv[2].split(",")] if len(sys.argv) > 2 else [64, 256]
    steps = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    repeats = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    torch.set_num_interop_threads(1)
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"torch_cpu_step.py: torch {torch.__version__}, CPU {cpu}, {os.cpu_count()} CPUs, "
          f"mkldnn {torch.backends.mkldnn.is_available()}, FP32 eager", flush=True)
    for t in sorted({1, threads}):
        torch.set_num_threads(t)
        for b in batches:
            G, D, opt_g, opt_d, data = make(b)
            med, all_t = timed(lambda: train_step(b, G, D, opt_g, opt_d, data), steps, repeats)
            print(json.dumps({"bench": "torch_cpu_step", "cpu": cpu, "threads": t, "batch": b, "critic_steps": CRITIC_STEPS,
                              "steps": steps, "repeats": repeats, "s_per_step_median": round(med, 4),
                              "s_per_step_all": [round(v, 4) for v in all_t], "steps_per_s": round(1 / med, 3)}), flush=True)
            z = torch.full((b, Z_DIM), 0.5)
            tau = data["tau"][torch.arange(b) % data["tau"].shape[0]].contiguous()  # a scene per seed

            def gen():
                with torch.no_grad():
                    return G.mlp(torch.cat([z, G.enc(tau)], 1))

            med, all_t = timed(gen, max(10, steps), repeats)
            print(json.dumps({"bench": "torch_cpu_generator_forward", "cpu": cpu, "threads": t, "batch": b,
                              "ms_median": round(1e3 * med, 3), "ms_all": [round(1e3 * v, 3) for v in all_t],
                              "seeds_per_s": round(b / med, 1)}), flush=True)


if __name__ == "__main__":
    main()
