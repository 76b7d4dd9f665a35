"""A recurrent student of the ``airframe-hover`` teacher under ``realistic`` (an experiment, outside the package).

    python scripts/recurrent_student.py train OUT [--rounds 9] [--drones 1024] [--branch-lr-scale 10]
    python scripts/recurrent_student.py train OUT --from-scratch [--first-epochs 30 --first-noise 0.1 --beta 0.7]
    python scripts/recurrent_student.py evaluate OUT.pt [--realism realistic]

The student is a GRU beside (or instead of) the shipped ``any-vehicle`` network: its hidden state
sees every step of the episode, not the last 16, so it could identify the episode's lag, latency,
mass and motor gains from a longer history (docs/notebook/vehicles.md, "2026-12-25 (sixteenth
session)", has what it measured).

- ``train`` (default): ``any-vehicle``'s network (or ``--start``'s, a pilot of the same shape),
  with a GRU that reads the hover's observation and the newest command and adds into its first
  layer and its action layer through weights that start at zero, so that round 0 flies exactly
  as that pilot. ``--branch-lr-scale`` sets
  the GRU's step size against the body's (0: the body alone, the control run).
- ``train --from-scratch``: a GRU network alone on the hover's observation and the last command.
- Every round the student flies (the first, from scratch, the teacher: DAgger), the teacher labels
  each state, and Adam fits all rounds' samples in windows of 50 steps, the hidden state carried
  from window to window and zeroed at each episode's start (truncated back-propagation).
- ``evaluate``: the hover's evaluation (100 episodes from EVAL_SEED) on the three presets, the
  five held-out airframes and drawn ones, as ``scripts/fly_teacher.py`` flies the teacher.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from torch import nn

from agilequad.dynamics.vehicles import HELD_OUT, VEHICLES
from agilequad.envs.actions import action_to_normalised, normalised_to_action
from agilequad.envs.factory import make_batch
from agilequad.evaluation import EVAL_SEED, evaluate
from agilequad.evaluation.pilot import load_pilot
from agilequad.training.teachers import make_teacher

TEACHER = {"estimator": True, "motor_lead": 0.5, "max_attitude_error": 0.5}
SCRATCH_ENV = {"vehicle": "any", "action_mode": "command", "control_rate_hz": 100, "action_history": 1,
               "error_integral": True, "reward_weights": {"in_tolerance": 5.0}}  # fmt: skip
GRU_INPUTS = 23  # the hover's observation (19) and the newest command (4): the first entries of both layouts
HIDDEN = 64
WINDOW = 50  # steps of truncated back-propagation


def _normalised(student: nn.Module, x: torch.Tensor) -> torch.Tensor:
    return torch.clamp((x - student.mean) / student.std, -10.0, 10.0)


class ScratchStudent(nn.Module):
    """tanh(Linear) -> GRU -> [its output, the input layer's] -> tanh MLP -> tanh: four normalised commands."""

    def __init__(self, obs_dim: int, width: int = 128) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(obs_dim))
        self.register_buffer("std", torch.ones(obs_dim))
        self.inp = nn.Sequential(nn.Linear(obs_dim, width), nn.Tanh())
        self.gru = nn.GRU(width, HIDDEN)
        self.out = nn.Sequential(nn.Linear(HIDDEN + width, width), nn.Tanh(), nn.Linear(width, 4), nn.Tanh())

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z = self.inp(_normalised(self, x))
        y, h = self.gru(z, h)
        return self.out(torch.cat([y, z], -1)), h

    def param_groups(self, lr: float) -> list[dict]:
        return [{"params": list(self.parameters()), "lr": lr}]


class BranchStudent(nn.Module):
    """``any-vehicle``'s network (two tanh layers of 256, a tanh action layer) with a GRU branch
    added into its first layer and its action layer through zero-initialised weights."""

    def __init__(self, obs_dim: int, width: int = 256, branch_lr_scale: float = 1.0) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(obs_dim))
        self.register_buffer("std", torch.ones(obs_dim))
        self.l1, self.l2, self.la = nn.Linear(obs_dim, width), nn.Linear(width, width), nn.Linear(width, 4)
        self.gin = nn.Sequential(nn.Linear(GRU_INPUTS, 64), nn.Tanh())
        self.gru = nn.GRU(64, HIDDEN)
        self.v1, self.ua = nn.Linear(HIDDEN, width, bias=False), nn.Linear(HIDDEN, 4, bias=False)
        nn.init.zeros_(self.v1.weight)
        nn.init.zeros_(self.ua.weight)
        self.branch_lr_scale = branch_lr_scale

    def start_from(self, pilot) -> None:
        """Copy the shipped pilot's actor and its observation statistics."""
        net = pilot.policy.mlp_extractor.policy_net
        for mine, theirs in ((self.l1, net[0]), (self.l2, net[2]), (self.la, pilot.policy.action_net[0])):
            mine.load_state_dict(theirs.state_dict())
        mean, std, _clip = pilot._norm
        self.mean[:] = torch.as_tensor(mean)
        self.std[:] = torch.as_tensor(std)

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        xn = _normalised(self, x)
        g, h = self.gru(self.gin(xn[..., :GRU_INPUTS]), h)
        z = torch.tanh(self.l2(torch.tanh(self.l1(xn) + self.v1(g))))
        return torch.tanh(self.la(z) + self.ua(g)), h

    def param_groups(self, lr: float) -> list[dict]:
        branch = [*self.gin.parameters(), *self.gru.parameters(), *self.v1.parameters(), *self.ua.parameters()]
        body = [p for p in self.parameters() if all(p is not q for q in branch)]
        groups = [{"params": body, "lr": lr}]
        if self.branch_lr_scale > 0:
            groups.append({"params": branch, "lr": lr * self.branch_lr_scale})
        return groups


def _run(student: nn.Module, x: torch.Tensor, h: torch.Tensor, start: torch.Tensor):
    """The student over steps ``x`` (T, B, D), its hidden state zeroed where ``start`` (T, B) is set."""
    outs, t = [], 0
    while t < len(x):
        h = h * (~start[t]).float()[None, :, None]
        u = t + 1
        while u < len(x) and not start[u].any():
            u += 1
        y, h = student(x[t:u], h)
        outs.append(y)
        t = u
    return torch.cat(outs), h


def fly(student, sim, teacher, steps: int, rng, noise: float, teacher_share: float):
    """One round: ``steps`` steps of every drone from fresh seeds, ended episodes restarted. Each
    step's flyer is the teacher with probability ``teacher_share``, the student otherwise; returns
    the raw observations, the teacher's labels, the episode starts and the episodes' success rate."""
    n, low, high = sim.n, sim.action_low, sim.action_high
    obs = np.empty((steps, n, sim.obs_dim), np.float32)
    labels = np.empty((steps, n, 4), np.float32)
    starts = np.zeros((steps, n), bool)
    h = torch.zeros(1, n, HIDDEN)
    sim.seed(rng.integers(0, 2**31, n).tolist())
    sim.reset()
    won = ended = 0
    for t in range(steps):
        starts[t] = sim.steps == 0
        obs[t] = sim.obs
        labels[t] = np.clip(action_to_normalised(teacher(obs[t].astype(np.float64)), low, high), -1.0, 1.0)
        action = labels[t]
        if teacher_share < 1.0:
            with torch.no_grad():
                h = h * torch.as_tensor(~starts[t]).float()[None, :, None]
                y, h = student(torch.as_tensor(obs[t])[None], h)
            action = np.where((rng.random(n) < teacher_share)[:, None], labels[t], y[0].numpy())
        action = np.clip(action + noise * rng.standard_normal((n, 4)), -1.0, 1.0)
        sim.step(normalised_to_action(action, low, high))
        done = np.flatnonzero(sim.terminated | sim.truncated)
        if done.size:
            won, ended = won + int(sim.success[done].sum()), ended + done.size
            sim.reset(done)
    return obs, labels, starts, won / max(ended, 1)


def fit(student, rounds: list, epochs: int, lr: float, columns: int, rng) -> float:
    """``epochs`` passes of Adam over every round's samples, ``columns`` drones' whole rounds a batch,
    a step per window; returns the mean action MSE of the passes."""
    optimizer = torch.optim.Adam(student.param_groups(lr))
    total, count = 0.0, 0
    for _ in range(epochs):
        jobs = [(r, cols) for r, (obs, _, _) in enumerate(rounds)
                for cols in np.array_split(rng.permutation(obs.shape[1]), max(1, obs.shape[1] // columns))]  # fmt: skip
        for j in rng.permutation(len(jobs)):
            r, cols = jobs[j]
            obs, labels, starts = rounds[r]
            x, y, s = torch.as_tensor(obs[:, cols]), torch.as_tensor(labels[:, cols]), torch.as_tensor(starts[:, cols])
            h = torch.zeros(1, len(cols), HIDDEN)
            for t0 in range(0, len(x), WINDOW):
                pred, h = _run(student, x[t0 : t0 + WINDOW], h, s[t0 : t0 + WINDOW])
                loss = ((pred - y[t0 : t0 + WINDOW]) ** 2).mean()
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(student.parameters(), 0.5)
                optimizer.step()
                h = h.detach()
                total, count = total + float(loss.detach()), count + 1
    return total / max(count, 1)


def train(args) -> None:
    rng = np.random.default_rng(args.seed)
    torch.manual_seed(args.seed)
    realism = {"preset": "realistic", "nominal_share": args.nominal_share}
    if args.from_scratch:
        env = SCRATCH_ENV
        sim = make_batch("hover", args.drones, realism=realism, **env)
        student = ScratchStudent(sim.obs_dim)
    else:
        pilot = load_pilot(args.start)
        env = {k: v for k, v in pilot.env_kwargs.items() if k != "reward_variant"}
        sim = make_batch("hover", args.drones, realism=realism, **env)
        student = BranchStudent(sim.obs_dim, branch_lr_scale=args.branch_lr_scale)
        student.start_from(pilot)
    teacher = make_teacher("airframe-hover", sim, **TEACHER)
    rounds = []
    for k in range(1 + args.rounds):
        t0 = time.perf_counter()
        first = k == 0 and args.from_scratch
        share = 1.0 if first else (args.beta**k if k and args.beta else 0.0)
        noise = args.first_noise if first else args.noise
        *samples, rate = fly(student, sim, teacher, args.steps, rng, noise, share)
        if first:  # the normalisation: the teacher's round's statistics, fixed from here on
            flat = samples[0].reshape(-1, sim.obs_dim).astype(np.float64)
            student.mean[:] = torch.as_tensor(flat.mean(0))
            student.std[:] = torch.as_tensor(flat.std(0) + 1e-3)
        rounds.append(tuple(samples))
        t1 = time.perf_counter()
        lr = args.lr * args.lr_decay**k
        loss = fit(student, rounds, args.first_epochs if first else args.epochs, lr, args.columns, rng)
        torch.save({"state": student.state_dict(), "env": env, "from_scratch": args.from_scratch}, args.out + ".pt")
        print(f"round {k}: flown by {'the teacher' if first else 'the student'} (teacher share {share:.2f}), "
              f"success {rate:.2f}, fly {t1 - t0:.0f} s, fit {time.perf_counter() - t1:.0f} s, "
              f"action MSE {loss:.4f}", flush=True)  # fmt: skip


class RecurrentPilot:
    """A saved student as :func:`agilequad.evaluation.evaluate` flies a controller: bound to each
    batch it resets, its hidden state zero at the episodes' start."""

    name, dial, clips, action_mode = "recurrent-student", None, False, "command"

    def __init__(self, path: str) -> None:
        saved = torch.load(path)
        self.env_kwargs = saved["env"]
        obs_dim = saved["state"]["mean"].shape[0]
        self.student = ScratchStudent(obs_dim) if saved["from_scratch"] else BranchStudent(obs_dim)
        self.student.load_state_dict(saved["state"])

    def bind(self, sim):
        hidden = torch.zeros(1, sim.n, HIDDEN)
        low, high = sim.action_low, sim.action_high

        def act(obs: np.ndarray) -> np.ndarray:
            nonlocal hidden
            with torch.no_grad():
                y, hidden = self.student(torch.as_tensor(obs)[None], hidden)
            return normalised_to_action(y[0].numpy(), low, high)

        return act


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train")
    t.add_argument("out", help="path stem: OUT.pt is written after every round")
    t.add_argument("--rounds", type=int, default=9, help="DAgger rounds after the first")
    t.add_argument("--drones", type=int, default=1024)
    t.add_argument("--steps", type=int, default=500, help="steps per drone and round (one hover episode)")
    t.add_argument("--from-scratch", action="store_true")
    t.add_argument(
        "--start", default="any-vehicle", help="the pilot (a name or a model zip) whose network the branch joins"
    )
    t.add_argument("--branch-lr-scale", type=float, default=1.0)
    t.add_argument("--lr", type=float, default=1e-4)
    t.add_argument("--lr-decay", type=float, default=1.0, help="the step size of round k is lr * decay**k")
    t.add_argument("--epochs", type=int, default=2, help="passes over all samples after each round")
    t.add_argument("--first-epochs", type=int, default=2, help="after the teacher's round (--from-scratch)")
    t.add_argument("--noise", type=float, default=0.02, help="std of the executed actions' noise")
    t.add_argument("--first-noise", type=float, default=0.02, help="in the teacher's round (--from-scratch)")
    t.add_argument("--beta", type=float, default=0.0, help="round k's teacher share: beta**k (DAgger's mixture)")
    t.add_argument("--columns", type=int, default=16, help="drones per batch (each a round's whole flight)")
    t.add_argument("--nominal-share", type=float, default=0.3)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=int, default=2, help="torch's threads (1 for two runs side by side)")
    e = sub.add_parser("evaluate")
    e.add_argument("path")
    e.add_argument("--realism", default="realistic", help="a realism preset, or 'none'")
    e.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    if args.command == "train":
        torch.set_num_threads(args.threads)
        train(args)
        return
    pilot = RecurrentPilot(args.path)
    realism = None if args.realism == "none" else args.realism
    for name in (*VEHICLES, *HELD_OUT, "any"):
        result = evaluate(
            "hover", pilot, args.episodes, EVAL_SEED, {**pilot.env_kwargs, "vehicle": name, "realism": realism}
        )
        print(f"{name:22s} {100 * result.success_rate:5.1f} %", flush=True)


if __name__ == "__main__":
    main()
