#!/usr/bin/env python3
"""The training step of bench/bench_nn_gpu.cpp in PyTorch, for a same-GPU, same-run ratio.

The default architecture of docs/nn.md (GanModelConfig defaults, x_dim 28): an encoder per network
(conv 4x4 stride 2 pad 1 + leaky ReLU 0.2, channels 16, 32, 64, 64; flatten 2048; linear 64 + leaky),
G: [z (16), f] -> 256 x3 (leaky) -> 28 (identity head), D: [x, f] -> 256 x3 (leaky) -> 1.
One step: 5 critic updates (batch rows and tau gathered on the device, z ~ N(0, 1), G forward
without grad, eps ~ U(0, 1), D's encoder once, D's MLP on [real; fake] and at x^ with the same
features, the gradient penalty by double backward, lambda 10, Adam lr 1e-4, betas (0, 0.9)),
then one generator update (-E D(G(z))). FP32: TF32 off for matmul and cuDNN.
Eager and whole-step CUDA graph (torch.cuda.graph, capturable Adam). Then generator inference in
seeds per second (bench/bench_nn_gpu.cpp's cases). Skips without torch or a GPU.
Usage: python3 bench/torch_gan_step.py [steps, default 50] [batches, default 64,256,1024]
"""
import json
import sys
import time

try:
    import torch
except ImportError:
    print("torch_gan_step.py: no torch here; skipped")
    sys.exit(0)

if not torch.cuda.is_available():
    print("torch_gan_step.py: no CUDA device; skipped")
    sys.exit(0)

torch.backends.cuda.matmul.allow_tf32 = False
torch.backends.cudnn.allow_tf32 = False
torch.backends.cudnn.benchmark = True
dev = torch.device("cuda")
from torch_gan_model import CRITIC_STEPS, LAMBDA, X_DIM, Z_DIM, Cond  # noqa: E402 (after the torch check)


def run(batch, steps, graphed):
    torch.manual_seed(1)
    G, D = Cond(Z_DIM, X_DIM).to(dev), Cond(X_DIM, 1).to(dev)
    opt_g = torch.optim.Adam(G.parameters(), lr=1e-4, betas=(0.0, 0.9), eps=1e-8, capturable=graphed)
    opt_d = torch.optim.Adam(D.parameters(), lr=1e-4, betas=(0.0, 0.9), eps=1e-8, capturable=graphed)
    n_inst, n_rows = 64, 2048
    tau_all = torch.rand(n_inst, 4, 64, 128, device=dev)
    x_all = torch.rand(n_rows, X_DIM, device=dev) * 2 - 1
    inst_all = torch.arange(n_rows, device=dev) % n_inst
    d_params = list(D.parameters())
    g_params = list(G.parameters())

    def step():
        for _ in range(CRITIC_STEPS):
            rows = torch.randint(0, n_rows, (batch,), device=dev)
            inst = inst_all[rows]
            x_real, tau = x_all[rows], tau_all[inst]
            z = torch.randn(batch, Z_DIM, device=dev)
            with torch.no_grad():
                x_fake = G.mlp(torch.cat([z, G.enc(tau)], 1))
            eps = torch.rand(batch, 1, device=dev)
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
        rows = torch.randint(0, n_rows, (batch,), device=dev)
        tau = tau_all[inst_all[rows]]
        z = torch.randn(batch, Z_DIM, device=dev)
        x = G.mlp(torch.cat([z, G.enc(tau)], 1))
        loss_g = -D.mlp(torch.cat([x, D.enc(tau)], 1)).mean()
        opt_g.zero_grad(set_to_none=True)
        loss_g.backward(inputs=g_params)
        opt_g.step()
        return loss_d

    if not graphed:
        for _ in range(3):
            step()
        torch.cuda.synchronize()
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        torch.cuda.synchronize()
        return steps / (time.perf_counter() - t0)
    s = torch.cuda.Stream()
    s.wait_stream(torch.cuda.current_stream())
    with torch.cuda.stream(s):
        for _ in range(3):
            step()
    torch.cuda.current_stream().wait_stream(s)
    graph = torch.cuda.CUDAGraph()
    with torch.cuda.graph(graph):
        step()
    graph.replay()
    torch.cuda.synchronize()
    t0 = time.perf_counter()
    for _ in range(steps):
        graph.replay()
    torch.cuda.synchronize()
    return steps / (time.perf_counter() - t0)


def generator_seeds_per_s(n, per_seed):
    """G(z, tau) under no_grad: one shared scene (the encoder once, features expanded to n rows) or
    a scene per seed (the encoder on n images); z drawn on the GPU; output left on the GPU."""
    torch.manual_seed(2)
    G = Cond(Z_DIM, X_DIM).to(dev).eval()
    tau = torch.rand(n if per_seed else 1, 4, 64, 128, device=dev)
    z = torch.randn(n, Z_DIM, device=dev)

    def fwd():
        with torch.no_grad():
            f = G.enc(tau)
            if not per_seed:
                f = f.expand(n, -1)
            return G.mlp(torch.cat([z, f], 1))

    fwd()
    torch.cuda.synchronize()
    reps = 5 if n >= (1 << 20) else 20
    t0 = time.perf_counter()
    for _ in range(reps):
        fwd()
    torch.cuda.synchronize()
    return n * reps / (time.perf_counter() - t0)


def main():
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    batches = [int(b) for b in sys.argv[2].split(",")] if len(sys.argv) > 2 else [64, 256, 1024]
    name = torch.cuda.get_device_name(0)
    print(f"torch_gan_step.py: torch {torch.__version__}, GPU {name}, FP32 (TF32 off)")
    for b in batches:
        r = {"bench": "torch_step", "gpu": name, "batch": b, "steps": steps}
        r["eager_steps_per_s"] = round(run(b, steps, False), 2)
        try:
            r["graph_steps_per_s"] = round(run(b, steps, True), 2)
        except Exception as e:  # report, keep the eager number
            r["graph_error"] = str(e)[:200]
        print(json.dumps(r), flush=True)
    for per_seed, ns in ((0, (4096, 65536, 1 << 20)), (1, (256, 1024))):
        for n in ns:
            r = {"bench": "torch_generator", "gpu": name, "scene": "per seed" if per_seed else "shared", "batch": n,
                 "seeds_per_s": float(f"{generator_seeds_per_s(n, per_seed):.4g}")}
            print(json.dumps(r), flush=True)


if __name__ == "__main__":
    main()
