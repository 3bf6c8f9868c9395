"""Training loops: the ST-GCN action classifier and the unified CVAE (Eq. 2-11).

``train(cfg)`` runs what ``cfg['kind']`` names, in one process or under ``torchrun``
(DistributedDataParallel; gloo on CPU, nccl on CUDA). Features:

* seeded and repeatable (numpy batches / masks and torch draws seeded per rank);
* a tqdm bar with the running losses (rank 0), a CSV log ``log.csv`` in ``out_dir``;
* ``last.pt`` (full training state) written atomically every ``checkpoint_every`` steps and
  at the end; a new run in the same ``out_dir`` resumes from it (unless ``fresh``);
* stops at ``max_steps`` or after ``max_minutes`` of wall time (summed over resumes);
* writes the small inference export ``model.pt`` at the end;
* on CUDA, bfloat16 autocast (``train.amp``); on CPU, float32 with ``train.threads`` threads.

The CVAE options of issue 12 (config fields, all off by default): per-sample KL with free
bits and a beta schedule (``loss.reduction: sample``), the KL per term in nats and the
active latent units in the log; label dropout (for classifier-free guidance) and random
relabelling of the generative path with the classification loss on the requested label;
bone-length and floor terms; mirroring / bone scaling / short prefixes in the batches.
"""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
import torch.nn.functional as F
from torch import nn

from humotion.errors import ConfigError, ModelError
from humotion.fileio import atomic_write
from humotion.model.config import root_mode
from humotion.model import checkpoint as ckpt
from humotion.model.proportions import reference_lengths
from humotion.model import losses as L
from humotion.model.data import BatchSampler, action_labels, fit_normalizer, labels_by_dataset, load_windows
from humotion.model.networks import MotionDiscriminator, classifier_from_config, cvae_from_config
from humotion.motion.preprocess import Normalizer


class _Discriminators(nn.Module):
    """D_A (generative path) and D_B (reconstructive path) in one module, so one DDP wrapper
    synchronises both."""

    def __init__(self, features: int, channels: int, num_actions: int):
        super().__init__()
        self.d_a = MotionDiscriminator(features, channels, num_actions)
        self.d_b = MotionDiscriminator(features, channels, num_actions)

    def forward(self, real, gen, rec, action, gen_action=None):
        s_real_a, _ = self.d_a(real, action)
        s_gen, _ = self.d_a(gen, action if gen_action is None else gen_action)
        s_real_b, f_real_b = self.d_b(real, action)
        s_rec, f_rec = self.d_b(rec, action)
        return s_real_a, s_gen, s_real_b, s_rec, f_real_b, f_rec


def _setup_distributed(device_name: str):
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    if device_name == "auto":
        device_name = "cuda" if torch.cuda.is_available() else "cpu"
    if device_name == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device is cuda but no CUDA device is available", field="device")
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if device_name == "cuda" else "gloo")
    device = torch.device(device_name)
    if device_name == "cuda":
        local = int(os.environ.get("LOCAL_RANK", "0"))
        device = torch.device("cuda", local)
        torch.cuda.set_device(device)
    return rank, world, device


def _wrap(module: nn.Module, world: int, device: torch.device, find_unused: bool = False) -> nn.Module:
    if world == 1:
        return module
    ids = [device.index] if device.type == "cuda" else None
    return nn.parallel.DistributedDataParallel(module, device_ids=ids, find_unused_parameters=find_unused)


def _bare(module: nn.Module) -> nn.Module:
    return module.module if isinstance(module, nn.parallel.DistributedDataParallel) else module


def _norm_dict(norm: Normalizer) -> dict:
    return {"mean": torch.from_numpy(norm.mean), "std": torch.from_numpy(norm.std)}


def norm_from_dict(d: dict) -> Normalizer:
    return Normalizer(np.asarray(d["mean"], np.float32), np.asarray(d["std"], np.float32))


class _Log:
    """CSV log (rank 0), appended to on resume."""

    def __init__(self, path: Path, enabled: bool):
        self.path, self.enabled, self.fields = path, enabled, None

    def truncate_after(self, step: int) -> None:
        """Drop the rows past ``step``: a run stopped after logging them but before its next
        checkpoint repeats those steps when it resumes from ``step``."""
        if not self.enabled or not self.path.exists():
            return
        with open(self.path, newline="") as f:
            rows = list(csv.reader(f))
        if not rows or "step" not in rows[0]:
            return
        col = rows[0].index("step")
        keep = [rows[0]] + [r for r in rows[1:] if len(r) > col and int(float(r[col])) <= step]
        if len(keep) < len(rows):
            atomic_write(self.path, lambda f: csv.writer(f).writerows(keep), mode="w")

    def write(self, row: dict) -> None:
        if not self.enabled:
            return
        new = not self.path.exists()
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)


def _device_name(device: torch.device) -> str:
    if device.type == "cuda":
        return f"cuda ({torch.cuda.get_device_name(device)})"
    return f"cpu ({torch.get_num_threads()} thread(s))"


def _stop_now(step: int, max_steps: int, elapsed: float, max_minutes, world: int, device) -> bool:
    stop = step >= max_steps or (max_minutes is not None and elapsed >= 60.0 * max_minutes)
    if world > 1:
        flag = torch.tensor([1.0 if stop else 0.0], device=device)
        dist.all_reduce(flag, op=dist.ReduceOp.MAX)
        stop = bool(flag.item() > 0)
    return stop


def train(cfg: dict, *, fresh: bool = False, quiet: bool = False) -> Path:
    """Train what ``cfg`` describes; returns the path of the inference export ``model.pt``."""
    torch.set_num_threads(cfg["train"]["threads"])
    rank, world, device = _setup_distributed(cfg["device"])
    out_dir = Path(cfg["train"]["out_dir"])
    if rank == 0:
        out_dir.mkdir(parents=True, exist_ok=True)
    try:
        if cfg["kind"] == "classifier":
            return _ClassifierTrainer(cfg, rank, world, device, out_dir, fresh, quiet).run()
        return _CVAETrainer(cfg, rank, world, device, out_dir, fresh, quiet).run()
    finally:
        if world > 1 and dist.is_initialized():
            dist.barrier()
            dist.destroy_process_group()


class _Trainer:
    """What both trainers share: data, seeding, the loop, checkpoints, logs."""

    kind = ""

    def __init__(self, cfg, rank, world, device, out_dir: Path, fresh: bool, quiet: bool):
        self.cfg, self.rank, self.world, self.device, self.out_dir = cfg, rank, world, device, out_dir
        self.quiet = quiet
        torch.manual_seed(cfg["seed"] * 1000 + rank)
        self.actions = action_labels(cfg["data"])
        self.root = root_mode(cfg)
        self.train_ws = load_windows(cfg["data"], "train", self.actions, self.root, augment=True)
        self.norm = fit_normalizer(self.train_ws)
        tc = cfg["train"]
        aug = {k: tc[k] for k in ("short_prefix", "mirror", "bone_scale")} if self.kind == "cvae" else {"mirror": tc["mirror"]}
        self.sampler = BatchSampler(self.train_ws, self.norm, len(self.actions), tc["batch_size"],
                                    cfg["seed"], tc["balance"], rank, world, aug=aug, labels=self.actions)
        self.amp = bool(tc["amp"]) and device.type == "cuda"
        self.build()
        self.step, self.elapsed = 0, 0.0
        self.last = out_dir / "last.pt"
        if not fresh and self.last.exists():
            self.resume(ckpt.load(self.last))
        self.log = _Log(out_dir / "log.csv", rank == 0)
        self.log.truncate_after(self.step)

    # subclasses: build(), train_step() -> dict of floats, state() / load_state(), export()

    def resume(self, state: dict) -> None:
        if state.get("kind") != self.kind or state.get("actions") != self.actions:
            raise ModelError(f"{self.last}: checkpoint is for a different run (kind/actions); use a new out_dir or --fresh")
        self.load_state(state["state"])
        self.step, self.elapsed = state["step"], state["elapsed"]
        if self.world == 1 and state.get("sampler") is not None:
            self.sampler.set_state(state["sampler"])
            torch.set_rng_state(state["torch_rng"])
        else:
            self.sampler.rng = np.random.default_rng([self.cfg["seed"], self.rank, self.world, self.step])
        if self.rank == 0 and not self.quiet:
            print(f"resuming {self.kind} from {self.last} at step {self.step} ({self.elapsed / 60:.1f} min done)")

    def save_checkpoint(self) -> None:
        if self.rank != 0:
            return
        ckpt.save({
            "kind": self.kind, "config": self.cfg, "actions": self.actions, "step": self.step,
            "elapsed": self.elapsed, "state": self.state(), "sampler": self.sampler.state(),
            "torch_rng": torch.get_rng_state(), "normalizer": _norm_dict(self.norm), "world_size": self.world,
        }, self.last)

    def run(self) -> Path:
        tc = self.cfg["train"]
        bar = None
        if self.rank == 0 and tc["progress"] and not self.quiet:
            from tqdm import tqdm

            bar = tqdm(total=tc["max_steps"], initial=self.step, desc=f"train {self.kind}", dynamic_ncols=True)
        t0 = time.time() - self.elapsed
        running: dict[str, float] = {}
        while not _stop_now(self.step, tc["max_steps"], time.time() - t0, tc["max_minutes"], self.world, self.device):
            terms = self.train_step()
            self.step += 1
            for k, v in terms.items():
                running[k] = 0.9 * running.get(k, v) + 0.1 * v
            if bar is not None:
                bar.update(1)
                if self.step % tc["log_every"] == 0:
                    bar.set_postfix({k: f"{v:.3g}" for k, v in running.items()}, refresh=False)
            if self.step % tc["log_every"] == 0:
                self.log.write({"step": self.step, "elapsed_s": round(time.time() - t0, 2), **{k: round(v, 6) for k, v in terms.items()}})
            if self.step % tc["checkpoint_every"] == 0:
                self.elapsed = time.time() - t0
                self.save_checkpoint()
        self.elapsed = time.time() - t0
        if bar is not None:
            bar.close()
        self.save_checkpoint()
        export = self.out_dir / "model.pt"
        if self.rank == 0:
            ckpt.save(self.export(), export)
        return export

    def _export_base(self) -> dict:
        return {"format": ckpt.FORMAT, "kind": self.kind, "config": self.cfg, "actions": self.actions,
                "normalizer": _norm_dict(self.norm), "step": self.step, "elapsed": self.elapsed,
                "device": _device_name(self.device), "world_size": self.world}

    def autocast(self):
        """bfloat16 autocast on CUDA when ``train.amp`` (no loss scaling needed), else a no-op."""
        return torch.autocast("cuda", dtype=torch.bfloat16, enabled=self.amp)


class _ClassifierTrainer(_Trainer):
    """Cross-entropy on ground-truth windows (all frames given)."""

    kind = "classifier"

    def build(self):
        self.net = classifier_from_config(self.cfg["model"], len(self.actions)).to(self.device)
        self.ddp = _wrap(self.net, self.world, self.device)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=self.cfg["train"]["lr"], betas=tuple(self.cfg["train"]["betas"]))

    def train_step(self):
        x, valid, _, a, _ = self.sampler()
        x, y = x.to(self.device), a.argmax(1).to(self.device)
        self.ddp.train()
        with self.autocast():
            logits = self.ddp(x)
            loss = F.cross_entropy(logits.float(), y)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        return {"ce": loss.item(), "acc": (logits.argmax(1) == y).float().mean().item()}

    def state(self):
        return {"net": self.net.state_dict(), "opt": self.opt.state_dict()}

    def load_state(self, s):
        self.net.load_state_dict(s["net"])
        self.opt.load_state_dict(s["opt"])

    def export(self):
        return {**self._export_base(), "state": self.net.state_dict()}


def a_d(act, a):
    """The label a discriminator sees: the window's own (``a``) where the generator's was
    dropped, so D_A / D_B stay conditioned; None without labels."""
    if act is None:
        return None
    dropped = act.sum(dim=1, keepdim=True) == 0
    return torch.where(dropped, a, act)


class _CVAETrainer(_Trainer):
    """Both CVAE paths, D_A / D_B, and the frozen pre-trained classifier of Eq. (10)."""

    kind = "cvae"

    def build(self):
        from humotion.motion.canonical import CANONICAL_JOINTS

        cfg, A = self.cfg, len(self.actions)
        self.use_actions = cfg["model"]["actions"]
        self.same_set = labels_by_dataset(self.train_ws, A)
        self.norm_std = torch.from_numpy(self.norm.std)[None, :, None]
        self.norm_mean = torch.from_numpy(self.norm.mean)[None, :, None]
        self.feet = [CANONICAL_JOINTS.index(n) for n in ("l_ankle", "l_toe", "r_ankle", "r_toe")]
        self.gen = cvae_from_config(cfg["model"], A).to(self.device)
        self.disc = _Discriminators(63, cfg["model"]["disc_channels"], A if self.use_actions else 0).to(self.device)
        self.g = _wrap(self.gen, self.world, self.device)
        # the generator step uses D_B's features, not its score head
        self.d = _wrap(self.disc, self.world, self.device, find_unused=True)
        betas = tuple(cfg["train"]["betas"])
        self.opt_g = torch.optim.Adam(self.gen.parameters(), lr=cfg["train"]["lr"], betas=betas)
        self.opt_d = torch.optim.Adam(self.disc.parameters(), lr=cfg["train"]["lr"], betas=betas)
        self.classifier = None
        if self.use_actions and cfg["loss"]["lambda_c"] > 0:
            if not cfg["train"]["classifier"]:
                raise ConfigError("a CVAE with actions needs train.classifier (a pre-trained classifier checkpoint)",
                                  field="train.classifier")
            c = ckpt.load(cfg["train"]["classifier"])
            if self.root == "none":
                raise ConfigError("the classification loss needs the root trajectory (model.root_trajectory)",
                                  field="loss.lambda_c")
            if c["kind"] != "classifier" or c["actions"] != self.actions:
                raise ModelError(f"{cfg['train']['classifier']}: not a classifier for these {A} actions")
            self.classifier = classifier_from_config(c["config"]["model"], A)
            self.classifier.load_state_dict(c["state"])
            self.classifier.to(self.device).eval().requires_grad_(False)
            # affine map from this model's normalised features to the classifier's
            cn = norm_from_dict(c["normalizer"])
            self.cl_scale = torch.from_numpy(self.norm.std / cn.std)[None, :, None].to(self.device)
            self.cl_shift = torch.from_numpy((self.norm.mean - cn.mean) / cn.std)[None, :, None].to(self.device)

    def _scores(self, x, valid):
        """Classifier probabilities of normalised CVAE features (root velocities are summed
        into the root positions the classifier was trained on)."""
        if self.root == "velocity":
            std = torch.from_numpy(self.norm.std)[None, :, None].to(x.device)
            mean = torch.from_numpy(self.norm.mean)[None, :, None].to(x.device)
            raw = x * std + mean
            root = torch.cumsum(raw[:, :3] * valid[:, :3], dim=2) - raw[:, :3, :1] * valid[:, :3, :1]
            x = torch.cat([(root - mean[:, :3]) / std[:, :3], x[:, 3:]], dim=1)
        xc = (x * self.cl_scale + self.cl_shift) * valid
        return F.softmax(self.classifier(xc), dim=1)

    def _labels(self, a: torch.Tensor, given_share: torch.Tensor | None = None):
        """Label dropout and relabelling of one batch.

        ``given_share`` (B,): the share of each window's valid entries that are visible; only
        windows at or below ``train.relabel_max_given`` are relabelled (asking for another
        label where most of the motion is given asks for the impossible: the given frames are
        the window's own action, so the classifier is only fooled by distorting the gap).

        Returns (act: (B, A) the label both paths get, zeros where dropped; gen_act: the label
        the generative path is asked for; relabelled: (B,) 1 where that is another label of the
        window's dataset) -- or Nones without labels."""
        if not self.use_actions:
            return None, None, None
        tc, rng, B = self.cfg["train"], self.sampler.rng, a.shape[0]
        keep = torch.from_numpy((rng.random(B) >= tc["label_dropout"]).astype(np.float32)).to(a.device)
        act = a * keep[:, None]
        relabel = np.zeros(B, np.float32)
        gen_act = act.clone()
        if tc["relabel"] > 0:
            sets = self.train_ws.datasets[self.sampler.last_idx] if self.train_ws.datasets is not None else np.zeros(B, int)
            own = a.argmax(1).cpu().numpy()
            pick = rng.random(B) < tc["relabel"]
            if given_share is not None and tc["relabel_max_given"] < 1.0:
                pick &= given_share.detach().cpu().numpy() <= tc["relabel_max_given"]
            for b in np.flatnonzero(pick):
                others = self.same_set[sets[b]][self.same_set[sets[b]] != own[b]]
                if others.size:
                    gen_act[b] = F.one_hot(torch.tensor(int(rng.choice(others))), a.shape[1]).float()
                    relabel[b] = 1.0
        return act, gen_act, torch.from_numpy(relabel).to(a.device)

    def _world(self, xn: torch.Tensor) -> torch.Tensor:
        """Normalised (B, K, T) -> feature units (B, J, 3, T) metres."""
        std = self.norm_std.to(xn.device)
        mean = self.norm_mean.to(xn.device)
        B, K, T = xn.shape
        return (xn * std + mean).view(B, K // 3, 3, T)

    def _kinematic_terms(self, out_c: torch.Tensor, x: torch.Tensor, valid: torch.Tensor, height: torch.Tensor) -> dict:
        """Bone-length error (metres) against the window's own bones, and the depth of the feet
        below the floor (world pelvis height at the anchor + the synthesized root path)."""
        from humotion.motion.canonical import CANONICAL

        lam, terms = self.cfg["loss"], {}
        f = self._world(out_c)
        vj = valid[:, ::3]
        if lam["lambda_bone"] > 0:
            terms["bone"] = L.bone_length_error(f, self._world(x), vj, CANONICAL.parents)
        if lam["lambda_floor"] > 0 and self.root != "none":
            root_z = f[:, 0, 2].cumsum(dim=1) if self.root == "velocity" else f[:, 0, 2]  # (B, T), anchor frame 0
            feet_z = height.to(f.device)[:, None, None] + root_z[:, None] + f[:, self.feet, 2]
            terms["floor"] = L.floor_penetration(feet_z)
        return terms

    def compute_terms(self, x, valid, m, a):
        """Every loss term of Eq. (4)-(10) (and the options above) for one batch; returns
        (terms, gen_c, rec_c, act, gen_act, relabelled, extra log values)."""
        lam = self.cfg["loss"]
        given_share = m.sum(dim=(1, 2)) / valid.sum(dim=(1, 2)).clamp_min(1.0)
        act, gen_act, relabelled = self._labels(a, given_share)
        out = self.g(x, m, valid, act, gen_act)
        gen_c = valid * (m * x + (1 - m) * out["gen"])
        rec_c = valid * (m * x + (1 - m) * out["rec"])
        missing = 1.0 - given_share
        sigma = L.sigma_of_missing(missing, lam["sigma_min"])
        w_rec = (1.0 - m) * valid if lam["recon_missing_only"] else valid
        log = {"au": float(L.active_units(out["mu_q"]))}
        if lam["reduction"] == "entry":
            terms = {
                "kl_g": L.kl_gaussians(out["mu_q"], out["logvar_q"], out["mu_p"], out["logvar_p"]),
                "kl_p": L.kl_to_smooth_prior(out["mu_q"], out["logvar_q"], sigma),
                "m_r": L.masked_l1(out["rec"], x, w_rec),
                "m_g": L.masked_l1(out["gen"], x, m),
            }
            if lam["lambda_prior"] > 0:
                terms["prior"] = L.kl_gaussians(out["mu_q"].detach(), out["logvar_q"].detach(), out["mu_p"], out["logvar_p"])
        else:
            per_entry = 1.0 / x[0].numel()  # both sums over K * T, so the lambdas keep their scale
            logvar_s = (2.0 * torch.log(sigma)).view(-1, 1, 1).expand_as(out["mu_q"])
            kl_g_obj, kl_g = L.kl_free_bits(L.kl_elements(out["mu_q"], out["logvar_q"], out["mu_p"], out["logvar_p"]), lam["free_bits"])
            kl_p_obj, kl_p = L.kl_free_bits(L.kl_elements(out["mu_q"], out["logvar_q"], torch.zeros_like(out["mu_q"]), logvar_s), lam["free_bits"])
            terms = {"kl_g": kl_g * per_entry, "kl_p": kl_p * per_entry,
                     "kl_g_obj": kl_g_obj * per_entry, "kl_p_obj": kl_p_obj * per_entry,
                     "m_r": L.summed_l1(out["rec"], x, w_rec), "m_g": L.summed_l1(out["gen"], x, m)}
            log.update(kl_g_nats=kl_g.item(), kl_p_nats=kl_p.item())
            if lam["lambda_prior"] > 0:
                terms["prior"] = L.kl_elements(out["mu_q"].detach(), out["logvar_q"].detach(), out["mu_p"],
                                               out["logvar_p"]).sum(dim=(1, 2)).mean() * per_entry
        for name, out_c in (("gen", gen_c), ("rec", rec_c)):
            for k, v in self._kinematic_terms(out_c, x, valid, self.sampler.height).items():
                terms[k] = terms.get(k, 0.0) + v
        return terms, gen_c, rec_c, act, gen_act, relabelled, log

    def train_step(self):
        lam = self.cfg["loss"]
        x, valid, m, a, idx = self.sampler()
        self.sampler.last_idx = idx
        x, valid, m, a = (t.to(self.device) for t in (x, valid, m, a))
        self.g.train()
        with self.autocast():
            terms, gen_c, rec_c, act, gen_act, relabelled, log = self.compute_terms(x, valid, m, a)
            # discriminator step (LSGAN for both)
            s_real_a, s_gen, s_real_b, s_rec, _, _ = self.d(x, gen_c.detach(), rec_c.detach(), a_d(act, a), a_d(gen_act, a))
            loss_d = L.lsgan_discriminator(s_real_a.float(), s_gen.float()) + L.lsgan_discriminator(s_real_b.float(), s_rec.float())
        self.opt_d.zero_grad(set_to_none=True)
        loss_d.backward()
        self.opt_d.step()
        # generator step
        with self.autocast():
            _, s_gen, _, _, f_real_b, f_rec = self.d(x, gen_c, rec_c, a_d(act, a), a_d(gen_act, a))
            terms["ad_g"] = L.lsgan_generator(s_gen.float())
            terms["ad_r"] = L.feature_matching([f.float() for f in f_rec], [f.float() for f in f_real_b])
            if self.classifier is not None:
                real_scores = self._scores(x, valid).detach()
                own = None if relabelled is None else 1.0 - relabelled
                terms["c"] = L.classification_l1(self._scores(gen_c, valid), real_scores, own) + \
                    L.classification_l1(self._scores(rec_c, valid), real_scores)
                if relabelled is not None:  # logged apart from c (0 in a batch with none relabelled)
                    terms["relabel"] = (L.requested_label_nll(self._scores(gen_c, valid), gen_act, relabelled)
                                        if relabelled.sum() > 0 else torch.zeros((), device=x.device))
            kl_weight = L.beta(self.step, lam["beta_schedule"], lam["beta_steps"])
            loss = L.generator_objective({k: v.float() if torch.is_tensor(v) else v for k, v in terms.items()}, lam, kl_weight)
        self.opt_g.zero_grad(set_to_none=True)
        loss.backward()
        self.opt_g.step()
        log["beta"] = kl_weight
        return {"loss": loss.item(), "d": loss_d.item(), **{k: float(v.detach()) if torch.is_tensor(v) else float(v) for k, v in terms.items()}, **log}

    def state(self):
        return {"gen": self.gen.state_dict(), "disc": self.disc.state_dict(),
                "opt_g": self.opt_g.state_dict(), "opt_d": self.opt_d.state_dict()}

    def load_state(self, s):
        self.gen.load_state_dict(s["gen"])
        self.disc.load_state_dict(s["disc"])
        self.opt_g.load_state_dict(s["opt_g"])
        self.opt_d.load_state_dict(s["opt_d"])

    def export(self):
        """Only what sampling needs: encoder A and the decoder (encoder B is training-only)."""
        state = {k: v for k, v in self.gen.state_dict().items() if not k.startswith("encoder_b.")}
        bones = reference_lengths(self.train_ws.positions, self.train_ws.known)
        return {**self._export_base(), "state": state, "bone_lengths": bones}
