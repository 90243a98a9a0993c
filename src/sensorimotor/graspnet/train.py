"""Training: seeded, image-wise split, Huber loss, plain-state-dict checkpoints, resumable.

The loss is the Huber (smooth L1) loss of the four maps (Wang et al. 2023, Sec. 2.3).
Every batch is drawn from a seeded generator keyed by (seed, step, rank), so a resumed
run draws the same batches as an uninterrupted one. A run folder holds:

- ``config.json``: the resolved configuration (network, training options, data),
- ``model.safetensors``: the latest weights; ``best.safetensors``: best validation,
- ``state.pt``: optimizer state and step (plain tensors, loaded ``weights_only=True``),
- ``log.jsonl``: one line per validation.

With several GPUs, start it through ``torchrun --nproc_per_node=N``: each process takes
a share of every batch and PyTorch's DistributedDataParallel averages the gradients.
"""

from __future__ import annotations

import fnmatch
import json
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from sensorimotor.errors import InputError
from sensorimotor.graspnet.checkpoint import load_state_dict, save_weights
from sensorimotor.graspnet.config import PAPER, GraspNetConfig
from sensorimotor.graspnet.data import (
    AugmentOptions,
    CropOptions,
    GraspSample,
    find_cornell,
    find_jacquard,
    load_cornell,
    load_jacquard,
    prepare_sample,
)
from sensorimotor.graspnet.evaluate import IOU_THRESHOLDS, EvalResult, image_success
from sensorimotor.graspnet.model import GraspNet
from sensorimotor.graspnet.targets import decode_grasps, draw_targets

__all__ = [
    "DEFAULT_CROP_PX",
    "DataSource",
    "TrainOptions",
    "TrainResult",
    "grasp_loss",
    "load_source",
    "split_images",
    "synthetic_samples",
    "train",
]

# Source pixels of the square crop the network sees, per data set.
DEFAULT_CROP_PX = {"cornell": 320.0, "jacquard": 1024.0, "synthetic": 320.0}


@dataclass(frozen=True)
class TrainOptions:
    """How to train."""

    steps: int = 2000  # optimizer steps in total (the learning rate schedule spans them)
    batch_size: int = 8  # images per step (over all processes)
    lr: float = 1e-3  # peak Adam learning rate
    min_lr_ratio: float = 0.05  # final learning rate / peak (cosine decay)
    warmup_steps: int = 50  # linear warm-up steps
    weight_decay: float = 0.0  # Adam weight decay
    seed: int = 0  # seeds the initial weights, the split (unless split_seed) and every batch
    split_seed: int | None = None  # seeds the validation split alone; keep it fixed across
    # fine-tuning runs so that they validate on the same images and their scores compare
    val_fraction: float = 0.1  # share of each source's images held out for validation
    synthetic_fraction: float = 0.5  # share of a batch drawn from synthetic scenes (if mixed)
    eval_every: int = 200  # steps between validations and checkpoints
    max_minutes: float | None = None  # stop (resumably) after this wall time, minutes
    threads: int = 2  # torch CPU threads
    window_px: int | None = None  # train on square windows of this side cut from the input
    full_size_steps: int = 0  # the last steps train on the whole input (no window)
    augment: AugmentOptions = field(default_factory=AugmentOptions)

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 1 or self.eval_every < 1:
            raise ValueError("steps, batch_size and eval_every must be >= 1")
        if self.lr <= 0:
            raise ValueError(f"lr must be positive, got {self.lr}")
        if not 0 <= self.val_fraction < 1:
            raise ValueError(f"val_fraction must be in [0, 1), got {self.val_fraction}")
        if self.window_px is not None and (self.window_px < 16 or self.window_px % 4):
            raise ValueError(f"window_px must be a multiple of 4 and >= 16, "
                             f"got {self.window_px}")
        if not 0 <= self.synthetic_fraction <= 1:
            raise ValueError(f"synthetic_fraction must be in [0, 1], "
                             f"got {self.synthetic_fraction}")


@dataclass(frozen=True)
class DataSource:
    """Images to learn from: a folder of a known format, or generated scenes."""

    format: str  # "cornell", "jacquard" or "synthetic"
    path: str = ""  # data folder (unused for "synthetic")
    exclude: tuple[str, ...] = ()  # glob patterns of image names never loaded (held out)
    include: tuple[str, ...] = ()  # glob patterns of image names to load (empty = all)
    count: int = 0  # number of synthetic scenes
    seed: int = 0  # synthetic scene seed
    crop_px: float | None = None  # crop side, source px (None = DEFAULT_CROP_PX[format])

    def __post_init__(self) -> None:
        if self.format not in DEFAULT_CROP_PX:
            raise ValueError(f"format must be one of {sorted(DEFAULT_CROP_PX)}, "
                             f"got {self.format!r}")
        if self.format == "synthetic" and self.count < 1:
            raise ValueError("a synthetic source needs count >= 1")
        if self.format != "synthetic" and not self.path:
            raise ValueError(f"a {self.format} source needs a path")

    @property
    def crop(self) -> CropOptions:
        return CropOptions(crop_px=self.crop_px or DEFAULT_CROP_PX[self.format])


def _selected(name: str, source: DataSource) -> bool:
    if any(fnmatch.fnmatch(name, p) for p in source.exclude):
        return False
    return not source.include or any(fnmatch.fnmatch(name, p) for p in source.include)


def synthetic_samples(count: int, seed: int, start: int = 0) -> list[GraspSample]:
    """``count`` rendered scenes (scene i from the generator keyed by (seed, i))."""
    from sensorimotor.sim.grasp_scenes import render_grasp_scene

    out = []
    for i in range(start, start + count):
        scene = render_grasp_scene(np.random.default_rng([seed, i]), name=f"synthetic{i:05d}")
        out.append(GraspSample(scene.rgb, scene.depth, scene.rects, scene.name))
    return out


def load_source(source: DataSource, *,
                on_warning: Callable[[str], None] | None = None) -> list[GraspSample]:
    """All samples of a source (a loader's warnings go to ``on_warning``)."""
    if source.format == "synthetic":
        return synthetic_samples(source.count, source.seed)
    finder, loader = ((find_cornell, load_cornell) if source.format == "cornell"
                      else (find_jacquard, load_jacquard))
    suffix = "cpos.txt" if source.format == "cornell" else "_grasps.txt"
    samples = []
    for path in finder(Path(source.path)):
        name = path.name[: -len(suffix)]
        if not _selected(name, source):
            continue
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sample = loader(path)
        for w in caught:
            if on_warning is not None:
                on_warning(str(w.message))
        samples.append(sample)
    if not samples:
        raise InputError(f"{source.path}: no images left after include/exclude")
    return samples


def split_images(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Image-wise seeded split of ``n`` images: (train indices, validation indices)."""
    order = np.random.default_rng([seed, 7919]).permutation(n)
    n_val = round(n * val_fraction) if n > 1 else 0
    n_val = min(n_val, n - 1)
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def grasp_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Huber (smooth L1) loss summed over the four maps, each averaged over pixels."""
    return sum(F.smooth_l1_loss(pred[:, i], target[:, i]) for i in range(4))


def _lr(step: int, options: TrainOptions) -> float:
    if step < options.warmup_steps:
        return options.lr * (step + 1) / options.warmup_steps
    t = (step - options.warmup_steps) / max(options.steps - options.warmup_steps, 1)
    floor = options.lr * options.min_lr_ratio
    return floor + 0.5 * (options.lr - floor) * (1 + math.cos(math.pi * min(t, 1.0)))


@dataclass(frozen=True)
class TrainResult:
    """What a training run produced."""

    run_dir: Path
    step: int  # steps done
    finished: bool  # all ``steps`` done (False: stopped by max_minutes, resumable)
    train_loss: float  # mean loss of the last validation interval
    validation: dict  # last validation: loss and accuracy per source
    history: list[dict]  # every validation


def _batch(pools, weights, options: TrainOptions, step: int, rank: int, world: int,
           inputs: str, size: int) -> tuple[torch.Tensor, torch.Tensor]:
    rng = np.random.default_rng([options.seed, step, rank])
    n = options.batch_size // world + (rank < options.batch_size % world)
    window = options.window_px
    if window is not None and (window >= size or step >= options.steps - options.full_size_steps):
        window = None
    xs, ys = [], []
    for _ in range(max(n, 1)):
        k = int(rng.choice(len(pools), p=weights))
        samples, crop = pools[k]
        sample = samples[int(rng.integers(len(samples)))]
        x, cropped = prepare_sample(sample, crop, rng=rng, augment=options.augment,
                                    inputs=inputs)
        y = draw_targets(cropped.rects, (size, size))
        if window is not None:
            # a window around a random labelled grasp (or anywhere, one time in five)
            if cropped.rects and rng.uniform() < 0.8:
                c = cropped.rects[int(rng.integers(len(cropped.rects)))].center_uv
                c = c + rng.uniform(-window / 4, window / 4, 2)
            else:
                c = rng.uniform(window / 2, size - window / 2, 2)
            u0 = int(np.clip(round(c[0] - window / 2), 0, size - window))
            v0 = int(np.clip(round(c[1] - window / 2), 0, size - window))
            x = x[:, v0:v0 + window, u0:u0 + window]
            y = y[:, v0:v0 + window, u0:u0 + window]
        xs.append(np.ascontiguousarray(x))
        ys.append(np.ascontiguousarray(y))
    return torch.from_numpy(np.stack(xs)), torch.from_numpy(np.stack(ys))


def _validate(model: GraspNet, val_sets, device) -> dict:
    """Loss and rectangle-metric accuracy on un-augmented validation images (one pass)."""
    model.eval()
    out = {}
    for name, samples, crop in val_sets:
        if not samples:
            continue
        losses, success = [], []
        for s in samples:
            x, cropped = prepare_sample(s, crop, inputs=model.config.inputs)
            y = draw_targets(cropped.rects, x.shape[1:])
            with torch.no_grad():
                p = model(torch.from_numpy(x)[None].to(device))
            losses.append(float(grasp_loss(p, torch.from_numpy(y)[None].to(device))))
            pred = decode_grasps(p[0].cpu().numpy(), 1)
            success.append(image_success(pred, cropped.rects, IOU_THRESHOLDS))
        ok = np.array(success, bool).reshape(len(samples), len(IOU_THRESHOLDS))
        res = EvalResult(IOU_THRESHOLDS, tuple(float(a) for a in ok.mean(0)), len(samples),
                         tuple(s.name for s in samples), ok)
        out[name] = {"loss": float(np.mean(losses)), **res.to_dict()}
    model.train()
    return out


def train(sources: Sequence[DataSource], run_dir: Path, *,
          config: GraspNetConfig = PAPER, options: TrainOptions = TrainOptions(),
          resume: bool = False, progress: bool = True,
          init_weights: Path | None = None,
          log: Callable[[str], None] | None = None) -> TrainResult:
    """Train a :class:`GraspNet` on ``sources`` into ``run_dir``.

    Parameters
    ----------
    sources : sequence of DataSource
        Image sets; each is split image-wise (``options.val_fraction``) into training and
        validation images. Validation uses un-augmented image-centre crops.
    run_dir : Path
        Output folder (see the module docstring). An existing run is refused unless
        ``resume`` is true, in which case it continues from its ``state.pt``.
    config : GraspNetConfig
        Network architecture.
    options : TrainOptions
        Training options.
    init_weights : Path, optional
        Start from these weights (safetensors or a plain state dict of the same
        configuration) instead of a random initialisation: fine-tuning. The optimizer
        and the learning-rate schedule start afresh.
    """
    from tqdm import tqdm

    run_dir = Path(run_dir)
    say = log or (lambda msg: None)
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    distributed = world > 1
    device = torch.device("cpu")
    if distributed:
        import torch.distributed as dist

        backend = "nccl" if torch.cuda.is_available() else "gloo"
        dist.init_process_group(backend)
        if torch.cuda.is_available():
            device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
            torch.cuda.set_device(device)
    elif torch.cuda.is_available():
        device = torch.device("cuda")
    torch.set_num_threads(options.threads)

    state_path = run_dir / "state.pt"
    if resume:
        if not state_path.is_file():
            raise InputError(f"{run_dir}: nothing to resume (no state.pt)")
        saved = json.loads((run_dir / "config.json").read_text())
        config = GraspNetConfig.from_dict(saved["model"])
    elif (run_dir / "config.json").exists():
        raise InputError(f"{run_dir}: already holds a run; use --resume or another --out")

    sources = list(sources)
    if not sources:
        raise ValueError("sources is empty")
    train_pools, val_sets = [], []
    for src in sources:
        samples = load_source(src, on_warning=say)
        tr, va = split_images(len(samples), options.val_fraction,
                              options.seed if options.split_seed is None else options.split_seed)
        train_pools.append(([samples[i] for i in tr], src.crop))
        val_sets.append((src.format, [samples[i] for i in va], src.crop))
        say(f"{src.format}: {len(tr)} training images, {len(va)} validation images "
            f"(validation: {', '.join(samples[i].name for i in va[:12])})")
    synth = [i for i, s in enumerate(sources) if s.format == "synthetic"]
    if synth and len(synth) < len(sources):
        weights = np.array([options.synthetic_fraction / len(synth) if s.format == "synthetic"
                            else (1 - options.synthetic_fraction) / (len(sources) - len(synth))
                            for s in sources])
    else:
        weights = np.full(len(sources), 1.0 / len(sources))
    weights = weights / weights.sum()

    torch.manual_seed(options.seed)
    model = GraspNet(config).to(device)
    opt = torch.optim.Adam(model.parameters(), lr=options.lr,
                           weight_decay=options.weight_decay)
    step, history = 0, []
    if resume:
        state, _ = load_state_dict(run_dir / "model.safetensors")
        model.load_state_dict(state)
        saved_state = torch.load(state_path, map_location=device, weights_only=True)
        opt.load_state_dict(saved_state["optimizer"])
        step = int(saved_state["step"])
        history = [json.loads(line) for line in
                   (run_dir / "log.jsonl").read_text().splitlines() if line.strip()]
        say(f"resuming {run_dir} at step {step}")
    elif init_weights is not None:
        state, _ = load_state_dict(Path(init_weights))
        try:
            model.load_state_dict(state)
        except RuntimeError as exc:
            raise InputError(f"{init_weights}: these weights do not fit the configuration "
                             f"{config.to_dict()}: {str(exc).splitlines()[0]}") from exc
        say(f"starting from the weights in {init_weights}")
    if not resume and rank == 0:
        run_dir.mkdir(parents=True, exist_ok=True)
        resolved = {"model": config.to_dict(), "train": asdict(options),
                    "init_weights": None if init_weights is None else str(init_weights),
                    "sources": [asdict(s) for s in sources],
                    "split": {name: [s.name for s in samples]
                              for name, samples, _ in val_sets}}
        (run_dir / "config.json").write_text(json.dumps(resolved, indent=2) + "\n")
    net = model
    if distributed:
        from torch.nn.parallel import DistributedDataParallel

        net = DistributedDataParallel(model, device_ids=[device] if device.type == "cuda"
                                      else None)
    model.train()
    best = max((h.get("score", -1.0) for h in history), default=-1.0)
    start = time.monotonic()
    losses: list[float] = []
    validation: dict = history[-1]["validation"] if history else {}
    bar = tqdm(total=options.steps, initial=step, desc="train", unit="step",
               disable=not progress or rank != 0)
    finished = True
    while step < options.steps:
        if options.max_minutes is not None and \
                time.monotonic() - start > 60 * options.max_minutes:
            finished = False
            break
        x, y = _batch(train_pools, weights, options, step, rank, world, config.inputs,
                      sources[0].crop.size_px)
        x, y = x.to(device), y.to(device)
        for group in opt.param_groups:
            group["lr"] = _lr(step, options)
        loss = grasp_loss(net(x), y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        step += 1
        bar.update(1)
        bar.set_postfix(loss=f"{np.mean(losses[-20:]):.4f}")
        if (step % options.eval_every == 0 or step == options.steps) and rank == 0:
            validation = _validate(model, val_sets, device)
            accs = [v["accuracy"]["0.25"] for v in validation.values()]
            score = float(np.mean(accs)) if accs else -float(np.mean(losses[-50:]))
            entry = {"step": step, "train_loss": float(np.mean(losses[-options.eval_every:])),
                     "lr": _lr(step - 1, options), "seconds": time.monotonic() - start,
                     "validation": validation, "score": score}
            history.append(entry)
            with (run_dir / "log.jsonl").open("a") as f:
                f.write(json.dumps(entry) + "\n")
            save_weights(model, run_dir / "model.safetensors", extra={"step": step})
            torch.save({"optimizer": opt.state_dict(), "step": step}, state_path)
            if score >= best:
                best = score
                save_weights(model, run_dir / "best.safetensors",
                             extra={"step": step, "score": score})
            say(f"step {step}: train loss {entry['train_loss']:.4f}, validation " +
                ", ".join(f"{k} loss {v['loss']:.4f} acc@0.25 {v['accuracy']['0.25']:.2f}"
                          for k, v in validation.items()))
    bar.close()
    if not finished and rank == 0:
        save_weights(model, run_dir / "model.safetensors", extra={"step": step})
        torch.save({"optimizer": opt.state_dict(), "step": step}, state_path)
    if distributed:
        import torch.distributed as dist

        dist.destroy_process_group()
    return TrainResult(run_dir, step, finished,
                       float(np.mean(losses[-options.eval_every:])) if losses else float("nan"),
                       validation, history)


def options_with(options: TrainOptions, **changes) -> TrainOptions:
    """``options`` with some fields changed (None values are ignored)."""
    return replace(options, **{k: v for k, v in changes.items() if v is not None})
