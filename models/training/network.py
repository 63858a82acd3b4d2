"""A compact anchor-free YOLOv8-style detector.

Backbone: Conv-BN-SiLU stem and stages of strided convs + C2f blocks, SPPF at the end; neck: PAN/FPN
(top-down then bottom-up with C2f); head: decoupled box (DFL, ``reg_max`` bins per side) and class
branches at strides 8, 16 and 32, no objectness.

In training mode :meth:`Detector.forward` returns the raw per-level maps; in export/inference mode
(``model.export = True`` or :meth:`Detector.predict`) it returns ultralytics' YOLOv8 layout
``[B, 4 + nc, N]``: centre x, centre y, width, height in input pixels (DFL decoded inside the graph)
then the class scores after sigmoid.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from torch import nn

STRIDES = (8, 16, 32)


@dataclass(frozen=True)
class NetConfig:
    nc: int = 2
    width: tuple[int, ...] = (16, 32, 64, 96, 128)  # stem, P2, P3, P4, P5 channels
    depth: tuple[int, ...] = (1, 1, 1, 1)  # C2f repeats in the P2..P5 stages
    neck_depth: int = 1
    reg_max: int = 16
    head_ch: tuple[int, int] = (0, 0)  # box and class branch channels; 0 = YOLOv8's rule
    imgsz: tuple[int, int] = (256, 320)  # (h, w)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> NetConfig:
        d = dict(d)
        for k in ("width", "depth", "imgsz", "head_ch"):
            if k in d:
                d[k] = tuple(d[k])
        return cls(**d)


PRESETS = {
    "tiny": NetConfig(width=(8, 16, 32, 48, 64), depth=(1, 1, 1, 1)),
    "small": NetConfig(width=(16, 32, 64, 96, 128), depth=(1, 1, 1, 1)),
    "medium": NetConfig(width=(16, 32, 64, 128, 192), depth=(1, 2, 2, 1)),
}


def autopad(k: int, p: int | None = None) -> int:
    return k // 2 if p is None else p


class Conv(nn.Module):
    """Conv2d + BatchNorm + SiLU."""

    def __init__(self, c1: int, c2: int, k: int = 1, s: int = 1, p: int | None = None, g: int = 1, act: bool = True):
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, autopad(k, p), groups=g, bias=False)
        self.bn = nn.BatchNorm2d(c2, eps=1e-3, momentum=0.03)
        self.act = nn.SiLU(inplace=True) if act else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))


class Bottleneck(nn.Module):
    def __init__(self, c1: int, c2: int, shortcut: bool = True, e: float = 1.0):
        super().__init__()
        c_ = int(c2 * e)
        self.cv1 = Conv(c1, c_, 3)
        self.cv2 = Conv(c_, c2, 3)
        self.add = shortcut and c1 == c2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.cv2(self.cv1(x))
        return x + y if self.add else y


class C2f(nn.Module):
    """CSP bottleneck with two convolutions (YOLOv8)."""

    def __init__(self, c1: int, c2: int, n: int = 1, shortcut: bool = False, e: float = 0.5):
        super().__init__()
        self.c = int(c2 * e)
        self.cv1 = Conv(c1, 2 * self.c, 1)
        self.cv2 = Conv((2 + n) * self.c, c2, 1)
        self.m = nn.ModuleList(Bottleneck(self.c, self.c, shortcut) for _ in range(n))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = list(self.cv1(x).chunk(2, 1))
        for m in self.m:
            y.append(m(y[-1]))
        return self.cv2(torch.cat(y, 1))


class SPPF(nn.Module):
    def __init__(self, c1: int, c2: int, k: int = 5):
        super().__init__()
        c_ = c1 // 2
        self.cv1 = Conv(c1, c_, 1)
        self.cv2 = Conv(c_ * 4, c2, 1)
        self.m = nn.MaxPool2d(k, 1, k // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = [self.cv1(x)]
        for _ in range(3):
            y.append(self.m(y[-1]))
        return self.cv2(torch.cat(y, 1))


class DFL(nn.Module):
    """Distribution focal loss integral: expected value of a softmax over ``reg_max`` bins."""

    def __init__(self, reg_max: int = 16):
        super().__init__()
        self.reg_max = reg_max
        self.conv = nn.Conv2d(reg_max, 1, 1, bias=False).requires_grad_(False)
        self.conv.weight.data[:] = torch.arange(reg_max, dtype=torch.float).view(1, reg_max, 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, 4*reg_max, A) -> (B, 4, A)
        b, _, a = x.shape
        return self.conv(x.view(b, 4, self.reg_max, a).transpose(2, 1).softmax(1)).view(b, 4, a)


def make_anchors(shapes: list[tuple[int, int]], strides: tuple[int, ...], offset: float = 0.5,
                 device: torch.device | None = None, dtype: torch.dtype = torch.float32
                 ) -> tuple[torch.Tensor, torch.Tensor]:
    """Anchor centres (A, 2) in grid units of their level and the stride of each anchor (A, 1)."""
    points, stride_t = [], []
    for (h, w), s in zip(shapes, strides, strict=True):
        sx = torch.arange(w, device=device, dtype=dtype) + offset
        sy = torch.arange(h, device=device, dtype=dtype) + offset
        yy, xx = torch.meshgrid(sy, sx, indexing="ij")
        points.append(torch.stack((xx, yy), -1).view(-1, 2))
        stride_t.append(torch.full((h * w, 1), s, dtype=dtype, device=device))
    return torch.cat(points), torch.cat(stride_t)


def dist2bbox(distance: torch.Tensor, anchor_points: torch.Tensor, xywh: bool = True, dim: int = -1) -> torch.Tensor:
    """(left, top, right, bottom) distances from anchor points to boxes (xywh or xyxy)."""
    lt, rb = distance.chunk(2, dim)
    x1y1 = anchor_points - lt
    x2y2 = anchor_points + rb
    if xywh:
        return torch.cat(((x1y1 + x2y2) / 2, x2y2 - x1y1), dim)
    return torch.cat((x1y1, x2y2), dim)


class Detect(nn.Module):
    """Decoupled YOLOv8 head: per level a box branch (4*reg_max DFL logits) and a class branch (nc logits)."""

    def __init__(self, nc: int, ch: tuple[int, ...], reg_max: int = 16, strides: tuple[int, ...] = STRIDES,
                 head_ch: tuple[int, int] = (0, 0)):
        super().__init__()
        self.nc = nc
        self.reg_max = reg_max
        self.no = nc + 4 * reg_max
        self.strides = strides
        c2 = head_ch[0] or max(16, ch[0] // 4, reg_max * 4)
        c3 = head_ch[1] or max(ch[0], min(nc, 100))
        self.cv2 = nn.ModuleList(nn.Sequential(Conv(x, c2, 3), Conv(c2, c2, 3), nn.Conv2d(c2, 4 * reg_max, 1))
                                 for x in ch)
        self.cv3 = nn.ModuleList(nn.Sequential(Conv(x, c3, 3), Conv(c3, c3, 3), nn.Conv2d(c3, nc, 1)) for x in ch)
        self.dfl = DFL(reg_max)
        self.export = False

    def bias_init(self, imgsz: tuple[int, int] = (256, 320)) -> None:
        for a, b, s in zip(self.cv2, self.cv3, self.strides, strict=True):
            a[-1].bias.data[:] = 1.0
            # prior: ~5 objects per image of area imgsz, spread over the grid cells of this level
            b[-1].bias.data[: self.nc] = math.log(5 / self.nc / (imgsz[0] * imgsz[1] / s**2))

    def forward(self, xs: list[torch.Tensor]) -> list[torch.Tensor] | torch.Tensor:
        out = [torch.cat((self.cv2[i](x), self.cv3[i](x)), 1) for i, x in enumerate(xs)]
        if not self.export:
            return out
        return self.decode(out)

    def decode(self, feats: list[torch.Tensor]) -> torch.Tensor:
        """Per-level maps -> (B, 4 + nc, A): xywh in input pixels and sigmoid class scores."""
        b = feats[0].shape[0]
        shapes = [(int(f.shape[2]), int(f.shape[3])) for f in feats]
        anchors, strides = make_anchors(shapes, self.strides, device=feats[0].device, dtype=feats[0].dtype)
        x = torch.cat([f.view(b, self.no, -1) for f in feats], 2)
        box, cls = x.split((4 * self.reg_max, self.nc), 1)
        dbox = dist2bbox(self.dfl(box), anchors.t().unsqueeze(0), xywh=True, dim=1) * strides.t()
        return torch.cat((dbox, cls.sigmoid()), 1)


class Detector(nn.Module):
    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        w, d, nd = cfg.width, cfg.depth, cfg.neck_depth
        self.stem = Conv(3, w[0], 3, 2)  # /2
        self.p2 = nn.Sequential(Conv(w[0], w[1], 3, 2), C2f(w[1], w[1], d[0], True))  # /4
        self.p3 = nn.Sequential(Conv(w[1], w[2], 3, 2), C2f(w[2], w[2], d[1], True))  # /8
        self.p4 = nn.Sequential(Conv(w[2], w[3], 3, 2), C2f(w[3], w[3], d[2], True))  # /16
        self.p5 = nn.Sequential(Conv(w[3], w[4], 3, 2), C2f(w[4], w[4], d[3], True), SPPF(w[4], w[4]))  # /32
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.td4 = C2f(w[4] + w[3], w[3], nd)  # top-down P4
        self.td3 = C2f(w[3] + w[2], w[2], nd)  # top-down P3 (out, stride 8)
        self.down3 = Conv(w[2], w[2], 3, 2)
        self.bu4 = C2f(w[2] + w[3], w[3], nd)  # bottom-up P4 (out, stride 16)
        self.down4 = Conv(w[3], w[3], 3, 2)
        self.bu5 = C2f(w[3] + w[4], w[4], nd)  # bottom-up P5 (out, stride 32)
        self.head = Detect(cfg.nc, (w[2], w[3], w[4]), cfg.reg_max, head_ch=cfg.head_ch)
        self.head.bias_init(cfg.imgsz)

    @property
    def export(self) -> bool:
        return self.head.export

    @export.setter
    def export(self, value: bool) -> None:
        self.head.export = value

    def forward(self, x: torch.Tensor) -> list[torch.Tensor] | torch.Tensor:
        x = self.p2(self.stem(x))
        c3 = self.p3(x)
        c4 = self.p4(c3)
        c5 = self.p5(c4)
        t4 = self.td4(torch.cat((self.up(c5), c4), 1))
        o3 = self.td3(torch.cat((self.up(t4), c3), 1))
        o4 = self.bu4(torch.cat((self.down3(o3), t4), 1))
        o5 = self.bu5(torch.cat((self.down4(o4), c5), 1))
        return self.head([o3, o4, o5])

    def predict(self, x: torch.Tensor) -> torch.Tensor:
        feats = self.forward(x) if not self.export else None
        return self.head.decode(feats) if feats is not None else self.forward(x)


def n_params(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def count_gflops(model: nn.Module, imgsz: tuple[int, int] = (256, 320)) -> float:
    """GFLOPs (2 x multiply-accumulates) of the convolutions for one image, counted with forward hooks."""
    macs = [0]

    def hook(m: nn.Conv2d, _inp: tuple, out: torch.Tensor) -> None:
        k = m.kernel_size[0] * m.kernel_size[1] * (m.in_channels // m.groups)
        macs[0] += out.numel() * k

    hooks = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, nn.Conv2d)]
    was_training = model.training
    model.eval()
    with torch.no_grad():
        model(torch.zeros(1, 3, *imgsz))
    model.train(was_training)
    for h in hooks:
        h.remove()
    return 2 * macs[0] / 1e9
