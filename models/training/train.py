"""Train the detector on a YOLO-layout dataset, keep the best EMA checkpoint and export it to ONNX.

Wired as ``target-tracker train --data DIR --out models/NAME.onnx``; also ``python -m models.training.train``.

The learning-rate schedule (linear warm-up, cosine decay to ``lr * 0.01``) runs over ``--epochs``; when the
``--time-budget-min`` would be reached first, the schedule follows the clock instead so the run still ends
annealed (then it is only reproducible up to where the budget started to bind).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from models.training.data import (
    AugConfig,
    DatasetError,
    Split,
    iterate_batches,
    list_images,
    load_split,
    read_class_names,
    read_meta,
)
from models.training.loss import DetectionLoss
from models.training.network import PRESETS, Detector, NetConfig, count_gflops, n_params
from models.training.postprocess import postprocess
from perception.detection_metrics import ImageDetections, ImageTruth, evaluate

DEFAULT_MODEL = "t12"
MODEL_SIZES = {
    **PRESETS,
    # ~0.6 GFLOPs at 256x320: about 6-7 ms on one onnxruntime thread here
    "t12": NetConfig(width=(16, 32, 48, 64, 96), reg_max=10, head_ch=(40, 32)),
    "t8": NetConfig(width=(16, 24, 32, 64, 96), reg_max=8, head_ch=(32, 32)),
}


def _imgsz(text: str) -> tuple[int, int]:
    parts = [int(p) for p in str(text).replace("x", ",").split(",") if p.strip()]
    if len(parts) == 1:
        parts = parts * 2
    if len(parts) != 2 or any(p % 32 for p in parts):
        raise argparse.ArgumentTypeError(f"--imgsz must be H,W with multiples of 32 (got {text!r})")
    return parts[0], parts[1]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", required=True, help="YOLO-layout dataset folder (data.yaml, images/, labels/)")
    parser.add_argument("--out", required=True, help="ONNX file to write, e.g. models/rgb_detector.onnx")
    parser.add_argument("--epochs", type=int, default=30, help="epochs of the LR schedule (the time budget may stop "
                                                               "sooner)")
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--imgsz", type=_imgsz, default=(256, 320), help="input H,W (default 256,320)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-budget-min", type=float, default=40.0,
                        help="stop training after this many minutes and keep the best checkpoint")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (0: all cores; on a shared CPU 1 is often faster than 2)")
    parser.add_argument("--workdir", default=None, help="checkpoints and logs (default runs/train/<out stem>)")
    parser.add_argument("--resume", action="store_true", help="continue from workdir/last.pt")
    parser.add_argument("--model", default=DEFAULT_MODEL, choices=sorted(MODEL_SIZES), help="network size")
    parser.add_argument("--lr", type=float, default=0.002, help="AdamW peak learning rate")
    parser.add_argument("--weight-decay", type=float, default=5e-4)
    parser.add_argument("--warmup-iters", type=int, default=150)
    parser.add_argument("--bf16", action=argparse.BooleanOptionalAction, default=True,
                        help="bfloat16 autocast on CPU (faster on AMX/AVX512-BF16 cores)")
    parser.add_argument("--val-every", type=int, default=1, help="validate every N epochs (and at the end)")
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bar")


class ModelEMA:
    """Exponential moving average of the weights (ultralytics style, decay ramps up over ``tau`` updates)."""

    def __init__(self, model: nn.Module, decay: float = 0.9995, tau: float = 300.0, updates: int = 0):
        self.ema = copy.deepcopy(model).eval()
        for p in self.ema.parameters():
            p.requires_grad_(False)
        self.decay, self.tau, self.updates = decay, tau, updates

    def update(self, model: nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / self.tau))
        msd = model.state_dict()
        with torch.no_grad():
            for k, v in self.ema.state_dict().items():
                if v.dtype.is_floating_point:
                    v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
                else:
                    v.copy_(msd[k])


def build_optimizer(model: nn.Module, lr: float, weight_decay: float) -> torch.optim.Optimizer:
    decay, no_decay = [], []
    for mod in model.modules():
        for name, p in mod.named_parameters(recurse=False):
            if not p.requires_grad:
                continue
            if name == "weight" and isinstance(mod, nn.Conv2d):
                decay.append(p)
            else:
                no_decay.append(p)
    return torch.optim.AdamW([{"params": decay, "weight_decay": weight_decay},
                              {"params": no_decay, "weight_decay": 0.0}], lr=lr, betas=(0.9, 0.999))


@torch.no_grad()
def validate(model: Detector, split: Split, names: list[str], batch: int = 32, conf_pr: float = 0.25) -> dict:
    """mAP on ``split`` (input-pixel boxes) with score 0.001 detections; P/R at ``conf_pr``."""
    model.eval()
    dets, truths = [], []
    for imgs, _ in iterate_batches(split, batch, 0, 0, None, drop_last=False):
        out = model.head.decode(model(torch.from_numpy(imgs))).float().numpy()
        for o in out:
            b, s, c = postprocess(o, conf=0.001, iou=0.6, max_det=100)
            dets.append(ImageDetections(b, s, c))
    for c, b in zip(split.classes, split.boxes, strict=True):
        truths.append(ImageTruth(b.reshape(-1, 4), c))
    return evaluate(dets, truths, names, conf_threshold=conf_pr)


def _split_or_holdout(root: Path, imgsz: tuple[int, int], threads: int, progress: bool) -> tuple[Split, Split, str]:
    train = load_split(root, "train", imgsz, threads, progress)
    if list_images(root, "val"):
        return train, load_split(root, "val", imgsz, threads, progress), "val"
    # no val split: hold out every 10th training image (deterministic)
    idx = np.arange(len(train))
    hold = idx % 10 == 9 if len(train) >= 10 else idx == len(train) - 1
    if hold.all():
        hold[:] = False
        hold[-1] = True

    def take(mask: np.ndarray) -> Split:
        ii = np.where(mask)[0]
        return Split(train.images[ii], [train.classes[i] for i in ii], [train.boxes[i] for i in ii],
                     train.content[ii], [train.files[i] for i in ii], [train.orig_boxes[i] for i in ii])

    print(f"warning: {root / 'images' / 'val'} is missing; validating on a held-out 10% of train", file=sys.stderr)
    return take(~hold), take(hold), "train-holdout"


def _log(workdir: Path, rec: dict) -> None:
    with (workdir / "log.jsonl").open("a") as f:
        f.write(json.dumps(rec) + "\n")


def _fmt_metrics(m: dict) -> str:
    per = " ".join(f"{k}: AP50 {v['ap50']:.3f} P {v['precision']:.3f} R {v['recall']:.3f}"
                   for k, v in m["per_class"].items())
    return f"mAP50 {m['map50']:.4f} mAP50-95 {m['map50_95']:.4f} | {per}"


def main(args: argparse.Namespace) -> int:
    t_start = time.time()
    data = Path(args.data)
    out = Path(args.out)
    if not data.is_dir():
        print(f"error: dataset folder {data} does not exist", file=sys.stderr)
        return 2
    try:
        names = read_class_names(data)
        if not list_images(data, "train"):
            raise DatasetError(f"no training images in {data / 'images' / 'train'} (dataset missing or empty)")
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    workdir = Path(args.workdir) if args.workdir else Path("runs/train") / out.stem
    workdir.mkdir(parents=True, exist_ok=True)
    threads = args.threads or os.cpu_count() or 1
    torch.set_num_threads(threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed % 2**32)
    progress = not args.no_progress
    imgsz = tuple(args.imgsz)

    t0 = time.time()
    try:
        train_split, val_split, val_name = _split_or_holdout(data, imgsz, threads, progress)
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    load_s = time.time() - t0
    meta = read_meta(data)
    train_meta = {"path": str(data), "modality": meta.get("modality"), "seed": meta.get("seed"),
                  "generator_version": meta.get("generator_version"), "counts": meta.get("counts"),
                  "train_images": len(train_split), "val_images": len(val_split), "val_split": val_name}
    print(f"data {data}: train {len(train_split)} images / {train_split.n_boxes} boxes, {val_name} "
          f"{len(val_split)} / {val_split.n_boxes}, classes {names} (loaded in {load_s:.0f} s)", flush=True)

    cfg = NetConfig.from_dict({**MODEL_SIZES[args.model].to_dict(), "nc": len(names), "imgsz": imgsz})
    model = Detector(cfg)
    model = model.to(memory_format=torch.channels_last)
    ema = ModelEMA(model)
    opt = build_optimizer(model, args.lr, args.weight_decay)
    crit = DetectionLoss(cfg.nc, cfg.reg_max)
    aug = AugConfig()
    params = n_params(model)
    gflops = count_gflops(copy.deepcopy(model).float(), imgsz)
    print(f"model {args.model}: {params / 1e6:.3f} M params, {gflops:.3f} GFLOPs at {imgsz[0]}x{imgsz[1]}, "
          f"{threads} threads, bf16 {args.bf16}", flush=True)

    start_epoch, best, best_epoch, elapsed_prev, it_global = 0, -1.0, -1, 0.0, 0
    best_metrics: dict = {}
    last_pt, best_pt = workdir / "last.pt", workdir / "best.pt"
    if args.resume:
        if not last_pt.is_file():
            print(f"error: --resume but no checkpoint {last_pt}", file=sys.stderr)
            return 2
        ck = torch.load(last_pt, map_location="cpu", weights_only=False)
        model.load_state_dict(ck["model"])
        ema.ema.load_state_dict(ck["ema"])
        ema.updates = ck["ema_updates"]
        opt.load_state_dict(ck["optimizer"])
        start_epoch, best, best_epoch = ck["epoch"] + 1, ck["best"], ck["best_epoch"]
        elapsed_prev, it_global, best_metrics = ck["elapsed_s"], ck["iterations"], ck.get("best_metrics", {})
        print(f"resumed from {last_pt} at epoch {start_epoch}", flush=True)
    else:
        (workdir / "log.jsonl").write_text("")

    n_iter = max(1, len(train_split) // args.batch) if len(train_split) >= args.batch else 1
    total_iters = max(1, args.epochs * n_iter)
    budget_s = args.time_budget_min * 60
    t_train = time.time() - elapsed_prev
    epochs_run = start_epoch
    stop = False
    val_s_est = 0.0

    def lr_at(it: int, elapsed: float) -> float:
        if it < args.warmup_iters:
            return args.lr * (it + 1) / args.warmup_iters
        prog = max(it / total_iters, elapsed / max(budget_s - val_s_est, 1.0))
        prog = min(prog, 1.0)
        return args.lr * (0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * prog)))

    for epoch in range(start_epoch, args.epochs):
        model.train()
        sums = np.zeros(3)
        n_done = 0
        te = time.time()
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=n_iter, desc=f"epoch {epoch + 1}/{args.epochs}", unit="it", leave=True,
                       dynamic_ncols=True)
        for imgs, tg in iterate_batches(train_split, min(args.batch, len(train_split)), args.seed, epoch, aug):
            elapsed = time.time() - t_train
            lr = lr_at(it_global, elapsed)
            for g in opt.param_groups:
                g["lr"] = lr
            x = torch.from_numpy(imgs).contiguous(memory_format=torch.channels_last)
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.bf16):
                feats = model(x)
            loss, parts = crit(feats, torch.from_numpy(tg))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            opt.step()
            ema.update(model)
            it_global += 1
            n_done += 1
            sums += parts.numpy()
            if bar is not None:
                avg = sums / n_done
                bar.set_postfix(box=f"{avg[0]:.3f}", cls=f"{avg[1]:.3f}", dfl=f"{avg[2]:.3f}", lr=f"{lr:.2e}")
                bar.update(1)
            if time.time() - t_train + val_s_est > budget_s:
                stop = True
                break
        if bar is not None:
            bar.close()
        train_epoch_s = time.time() - te
        epochs_run = epoch + 1
        last_epoch = stop or epoch + 1 == args.epochs
        rec = {"epoch": epoch + 1, "iterations": it_global, "partial": stop and n_done < n_iter,
               "loss_box": sums[0] / max(n_done, 1), "loss_cls": sums[1] / max(n_done, 1),
               "loss_dfl": sums[2] / max(n_done, 1), "lr": lr_at(it_global, time.time() - t_train),
               "epoch_train_s": train_epoch_s}
        if (epoch + 1) % args.val_every == 0 or last_epoch:
            tv = time.time()
            m = validate(ema.ema, val_split, names)
            val_s_est = time.time() - tv
            rec.update({"val_map50": m["map50"], "val_map50_95": m["map50_95"], "val_precision": m["precision"],
                        "val_recall": m["recall"], "val_per_class": m["per_class"], "val_s": val_s_est})
            improved = m["map50_95"] > best
            if improved:
                best, best_epoch, best_metrics = m["map50_95"], epoch + 1, m
                torch.save({"ema": ema.ema.state_dict(), "cfg": cfg.to_dict(), "epoch": epoch + 1, "metrics": m,
                            "names": names, "seed": args.seed}, best_pt)
            print(f"epoch {epoch + 1}: loss box {rec['loss_box']:.3f} cls {rec['loss_cls']:.3f} "
                  f"dfl {rec['loss_dfl']:.3f} | val {_fmt_metrics(m)}{' *best' if improved else ''} "
                  f"({train_epoch_s:.0f} s train, {val_s_est:.0f} s val)", flush=True)
        rec["elapsed_s"] = time.time() - t_train
        _log(workdir, rec)
        torch.save({"model": model.state_dict(), "ema": ema.ema.state_dict(), "ema_updates": ema.updates,
                    "optimizer": opt.state_dict(), "epoch": epoch, "best": best, "best_epoch": best_epoch,
                    "elapsed_s": time.time() - t_train, "iterations": it_global, "best_metrics": best_metrics,
                    "cfg": cfg.to_dict()}, last_pt)
        if stop:
            print(f"time budget of {args.time_budget_min:g} min reached after {epochs_run} epochs", flush=True)
            break
    train_s = time.time() - t_train

    if not best_pt.is_file():
        print(f"error: no checkpoint was kept in {workdir}", file=sys.stderr)
        return 1
    from models.training.export import check_onnx, export_onnx, ort_latency_ms

    ck = torch.load(best_pt, map_location="cpu", weights_only=False)
    final = Detector(NetConfig.from_dict(ck["cfg"]))
    final.load_state_dict(ck["ema"])
    final.eval()
    export_onnx(final, out, names, train_meta=train_meta, train_seed=args.seed,
                description=f"target-tracker {meta.get('modality') or data.name} detector ({', '.join(names)}), "
                            f"YOLOv8-style anchor-free, best epoch {ck['epoch']} by val mAP@0.5:0.95")
    rng = np.random.default_rng(args.seed)
    checks = [rng.random((1, 3, *imgsz), dtype=np.float32) for _ in range(2)]
    for i in rng.choice(len(val_split), size=min(4, len(val_split)), replace=False):
        checks.append(np.ascontiguousarray(val_split.images[i][None, ..., ::-1].transpose(0, 3, 1, 2),
                                           dtype=np.float32) / np.float32(255))
    check = check_onnx(final, out, checks)  # raises ExportMismatch
    lat = ort_latency_ms(out, threads=1)
    summary = {
        "data": str(data), "out": str(out), "onnx_bytes": out.stat().st_size, "model": args.model,
        "net_config": cfg.to_dict(), "params": params, "gflops": gflops, "imgsz": list(imgsz),
        "epochs_requested": args.epochs, "epochs_run": epochs_run, "iterations": it_global, "batch": args.batch,
        "lr": args.lr, "bf16": args.bf16, "seed": args.seed, "threads": threads,
        "time_budget_min": args.time_budget_min, "train_wall_s": train_s, "load_s": load_s,
        "total_wall_s": time.time() - t_start, "best_epoch": ck["epoch"], "val": ck["metrics"],
        "ort_check": check, "ort_latency_1thread_bare": lat, "train_data": train_meta,
    }
    (workdir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"best epoch {ck['epoch']}: val {_fmt_metrics(ck['metrics'])}", flush=True)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB); ORT check max diff boxes "
          f"{check['max_abs_diff_boxes']:.2e} scores {check['max_abs_diff_scores']:.2e}; ORT 1-thread latency "
          f"{lat['median_ms']:.2f} ms (bare model); summary in {workdir / 'summary.json'}", flush=True)
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    add_arguments(p)
    sys.exit(main(p.parse_args()))
