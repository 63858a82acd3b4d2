"""YOLOv8 detection loss: task-aligned assignment (TAL), CIoU + DFL on the boxes, BCE on the classes.

Targets come as one (M, 6) tensor of ``image_index, class, x1, y1, x2, y2`` in input pixels.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from models.training.network import STRIDES, dist2bbox, make_anchors


def bbox_iou(box1: torch.Tensor, box2: torch.Tensor, ciou: bool = False, eps: float = 1e-7) -> torch.Tensor:
    """IoU (or CIoU) of xyxy boxes broadcast over the leading dims; result has a trailing dim of 1."""
    b1_x1, b1_y1, b1_x2, b1_y2 = box1.chunk(4, -1)
    b2_x1, b2_y1, b2_x2, b2_y2 = box2.chunk(4, -1)
    w1, h1 = b1_x2 - b1_x1, (b1_y2 - b1_y1).clamp(eps)
    w2, h2 = b2_x2 - b2_x1, (b2_y2 - b2_y1).clamp(eps)
    inter = (b1_x2.minimum(b2_x2) - b1_x1.maximum(b2_x1)).clamp(0) * \
            (b1_y2.minimum(b2_y2) - b1_y1.maximum(b2_y1)).clamp(0)
    union = w1 * h1 + w2 * h2 - inter + eps
    iou = inter / union
    if not ciou:
        return iou
    cw = b1_x2.maximum(b2_x2) - b1_x1.minimum(b2_x1)
    ch = b1_y2.maximum(b2_y2) - b1_y1.minimum(b2_y1)
    c2 = cw.pow(2) + ch.pow(2) + eps
    rho2 = ((b2_x1 + b2_x2 - b1_x1 - b1_x2).pow(2) + (b2_y1 + b2_y2 - b1_y1 - b1_y2).pow(2)) / 4
    v = (4 / math.pi**2) * ((w2 / h2).atan() - (w1 / h1).atan()).pow(2)
    with torch.no_grad():
        alpha = v / (v - iou + (1 + eps))
    return iou - (rho2 / c2 + v * alpha)


def bbox2dist(anchor_points: torch.Tensor, bbox: torch.Tensor, reg_max: int) -> torch.Tensor:
    """xyxy boxes -> (l, t, r, b) distances from anchor points, clamped into the DFL range."""
    x1y1, x2y2 = bbox.chunk(2, -1)
    return torch.cat((anchor_points - x1y1, x2y2 - anchor_points), -1).clamp_(0, reg_max - 1 - 0.01)


class TaskAlignedAssigner(nn.Module):
    """TOOD's assigner as in YOLOv8: align metric = score^alpha * IoU^beta over anchors inside a box, top-k."""

    def __init__(self, topk: int = 10, num_classes: int = 2, alpha: float = 0.5, beta: float = 6.0,
                 eps: float = 1e-9):
        super().__init__()
        self.topk = topk
        self.nc = num_classes
        self.alpha = alpha
        self.beta = beta
        self.eps = eps

    @torch.no_grad()
    def forward(self, pd_scores: torch.Tensor, pd_bboxes: torch.Tensor, anc_points: torch.Tensor,
                gt_labels: torch.Tensor, gt_bboxes: torch.Tensor, mask_gt: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """pd_scores (B, A, C) sigmoid, pd_bboxes (B, A, 4) xyxy, anc_points (A, 2), gt_labels (B, M, 1),
        gt_bboxes (B, M, 4), mask_gt (B, M, 1) -> target boxes (B, A, 4), target scores (B, A, C), fg (B, A)."""
        b, a, _ = pd_scores.shape
        m = gt_bboxes.shape[1]
        if m == 0:
            return (torch.zeros_like(pd_bboxes), torch.zeros_like(pd_scores),
                    torch.zeros(b, a, dtype=torch.bool, device=pd_scores.device))
        # anchors whose centre lies inside the gt box
        lt, rb = gt_bboxes.view(-1, 1, 4).chunk(2, 2)
        deltas = torch.cat((anc_points[None] - lt, rb - anc_points[None]), 2).view(b, m, a, 4)
        mask_in = deltas.amin(3).gt_(self.eps)  # (B, M, A)
        mask = mask_in * mask_gt  # (B, M, A)
        # alignment metric
        lbl = gt_labels.long().squeeze(-1).clamp(0, self.nc - 1)  # (B, M)
        bidx = torch.arange(b, device=pd_scores.device).view(-1, 1).expand(-1, m)
        scores = pd_scores[bidx, :, lbl]  # (B, M, A)
        ious = bbox_iou(gt_bboxes.unsqueeze(2), pd_bboxes.unsqueeze(1)).squeeze(-1).clamp_(0)  # (B, M, A)
        mask_b = mask.bool()
        scores = torch.where(mask_b, scores, 0.0)
        ious = torch.where(mask_b, ious, 0.0)
        align = scores.pow(self.alpha) * ious.pow(self.beta)
        # top-k candidates per gt
        k = min(self.topk, a)
        topk_idx = align.topk(k, dim=-1).indices  # (B, M, k)
        is_topk = torch.zeros_like(align).scatter_(-1, topk_idx, 1.0)
        mask_pos = is_topk * mask  # (B, M, A)
        # an anchor claimed by several gts goes to the one it overlaps most
        fg = mask_pos.sum(1)  # (B, A)
        if fg.max() > 1:
            multi = (fg.unsqueeze(1) > 1).expand(-1, m, -1)
            best = ious.argmax(1)  # (B, A)
            is_best = F.one_hot(best, m).permute(0, 2, 1).to(mask_pos.dtype)
            mask_pos = torch.where(multi, is_best, mask_pos)
            fg = mask_pos.sum(1)
        gt_idx = mask_pos.argmax(1)  # (B, A)
        fg_mask = fg > 0
        flat = gt_idx + torch.arange(b, device=gt_idx.device).view(-1, 1) * m
        t_labels = lbl.flatten()[flat]  # (B, A)
        t_bboxes = gt_bboxes.view(-1, 4)[flat]  # (B, A, 4)
        t_scores = F.one_hot(t_labels, self.nc).to(pd_scores.dtype)
        t_scores = torch.where(fg_mask.unsqueeze(-1), t_scores, 0.0)
        # normalise the soft targets: max metric per gt maps to the max IoU per gt
        align = align * mask_pos
        pos_align = align.amax(-1, keepdim=True)  # (B, M, 1)
        pos_iou = (ious * mask_pos).amax(-1, keepdim=True)
        norm = (align * pos_iou / (pos_align + self.eps)).amax(1).unsqueeze(-1)  # (B, A, 1)
        return t_bboxes, t_scores * norm, fg_mask


class DetectionLoss:
    """Sum of box (CIoU), class (BCE) and DFL losses times the batch size, like ultralytics."""

    def __init__(self, nc: int, reg_max: int = 16, strides: tuple[int, ...] = STRIDES,
                 box: float = 7.5, cls: float = 0.5, dfl: float = 1.5, topk: int = 10):
        self.nc = nc
        self.reg_max = reg_max
        self.strides = strides
        self.hyp = (box, cls, dfl)
        self.assigner = TaskAlignedAssigner(topk=topk, num_classes=nc)
        self.proj = torch.arange(reg_max, dtype=torch.float)

    def _targets(self, targets: torch.Tensor, batch: int) -> torch.Tensor:
        """(M, 6) -> (B, Mmax, 5) of class, x1, y1, x2, y2 padded with zeros."""
        if targets.shape[0] == 0:
            return torch.zeros(batch, 0, 5, device=targets.device)
        i = targets[:, 0].long()
        counts = torch.bincount(i, minlength=batch)
        out = torch.zeros(batch, int(counts.max()), 5, device=targets.device)
        for j in range(batch):
            sel = i == j
            n = int(sel.sum())
            if n:
                out[j, :n] = targets[sel, 1:]
        return out

    def decode(self, anchor_points: torch.Tensor, pred_dist: torch.Tensor) -> torch.Tensor:
        b, a, _ = pred_dist.shape
        d = pred_dist.view(b, a, 4, self.reg_max).softmax(3) @ self.proj.to(pred_dist.device, pred_dist.dtype)
        return dist2bbox(d, anchor_points, xywh=False)

    def dfl_loss(self, pred_dist: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        tl = target.long()
        tr = tl + 1
        wl = tr - target
        wr = 1 - wl
        return (F.cross_entropy(pred_dist, tl.view(-1), reduction="none").view(tl.shape) * wl
                + F.cross_entropy(pred_dist, tr.view(-1), reduction="none").view(tl.shape) * wr).mean(-1, keepdim=True)

    def __call__(self, feats: list[torch.Tensor], targets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Returns (loss * batch, detached [box, cls, dfl])."""
        b = feats[0].shape[0]
        no = self.nc + 4 * self.reg_max
        x = torch.cat([f.float().view(b, no, -1) for f in feats], 2)
        pred_distri, pred_scores = x.split((4 * self.reg_max, self.nc), 1)
        pred_scores = pred_scores.permute(0, 2, 1).contiguous()  # (B, A, C)
        pred_distri = pred_distri.permute(0, 2, 1).contiguous()  # (B, A, 4*R)
        shapes = [(int(f.shape[2]), int(f.shape[3])) for f in feats]
        anchor_points, stride_tensor = make_anchors(shapes, self.strides, device=x.device)

        gt = self._targets(targets.to(x.device).float(), b)
        gt_labels, gt_bboxes = gt.split((1, 4), 2)
        mask_gt = gt_bboxes.sum(2, keepdim=True).gt_(0.0)

        pred_bboxes = self.decode(anchor_points, pred_distri)  # grid units, xyxy
        t_bboxes, t_scores, fg = self.assigner(
            pred_scores.detach().sigmoid(), (pred_bboxes.detach() * stride_tensor).type(gt_bboxes.dtype),
            anchor_points * stride_tensor, gt_labels, gt_bboxes, mask_gt)
        t_scores_sum = max(t_scores.sum(), 1)

        loss = torch.zeros(3, device=x.device)
        loss[1] = F.binary_cross_entropy_with_logits(pred_scores, t_scores, reduction="none").sum() / t_scores_sum
        if fg.any():
            t_bboxes = t_bboxes / stride_tensor
            weight = t_scores.sum(-1)[fg].unsqueeze(-1)
            iou = bbox_iou(pred_bboxes[fg], t_bboxes[fg], ciou=True)
            loss[0] = ((1.0 - iou) * weight).sum() / t_scores_sum
            t_ltrb = bbox2dist(anchor_points, t_bboxes, self.reg_max)
            loss[2] = (self.dfl_loss(pred_distri[fg].view(-1, self.reg_max), t_ltrb[fg]) * weight).sum() / t_scores_sum
        loss = loss * torch.tensor(self.hyp, device=x.device)
        return loss.sum() * b, loss.detach()
