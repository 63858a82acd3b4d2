"""Convert MediaPipe's BlazePose person detector (``pose_detection.tflite``) to ONNX, op by op.

Why a converter of our own: ``tflite2onnx`` stops at the graph's ``DENSIFY`` ops, the runtime may not
depend on a TFLite interpreter, and a real-image-trained person detector under Apache-2.0 is worth a
build step. The model comes from the mediapipe 0.10.21 wheel (the last one that bundles its models);
the wheel is only unzipped, never installed.

Layout: every rank-4 activation is kept NCHW inside the ONNX graph (weights are transposed once at
conversion) and turned back to NHWC only where an op's meaning depends on it (``RESHAPE``, a
concatenation of non-image tensors, the outputs). The ONNX input is ``images`` [1, 3, 224, 224] RGB in
[0, 1], like the project's YOLO models, so the plugin reuses the shared letterbox; the graph maps it to
the [-1, 1] the TFLite model was trained on. Constant sub-graphs (``DEQUANTIZE`` of float16 or int8
weights, ``DENSIFY`` of sparse ones) are folded into float32 initialisers.

Check: a TFLite interpreter (``ai-edge-litert`` or ``tflite-runtime``, build-time only) runs the original
on the same inputs and the maximum absolute difference of both outputs is reported; without one, the
converted model is only sanity-checked (finite outputs, the right shapes).

    python -m models.training.convert_tflite --out models/person_blazepose.onnx [--wheel mediapipe-....whl]
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

MEDIAPIPE_VERSION = "0.10.21"
MEMBER = "mediapipe/modules/pose_detection/pose_detection.tflite"
OPSET = 17
NHWC_TO_NCHW = (0, 3, 1, 2)
NCHW_TO_NHWC = (0, 2, 3, 1)
# TensorType -> numpy dtype (the types a float model's constants come in)
DTYPES = {0: np.float32, 1: np.float16, 2: np.int32, 3: np.uint8, 4: np.int64, 7: np.int16, 9: np.int8}


class ConversionError(RuntimeError):
    """The TFLite graph uses something this converter does not translate."""


# -- fetching ----------------------------------------------------------------------------------------------------
def download_wheel(dest: Path, version: str = MEDIAPIPE_VERSION) -> Path:
    """``pip download`` the mediapipe wheel for this Python and platform (no install, no dependencies)."""
    subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", f"mediapipe=={version}", "-d", str(dest)],
                   check=True)
    wheels = sorted(dest.glob(f"mediapipe-{version}-*.whl"))
    if not wheels:
        raise ConversionError(f"pip download left no mediapipe {version} wheel in {dest}")
    return wheels[0]


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_member(wheel: Path, member: str = MEMBER) -> bytes:
    with zipfile.ZipFile(wheel) as z:
        return z.read(member)


def wheel_licence(wheel: Path) -> str:
    """The wheel's own ``License:`` line, so the metadata quotes the source rather than our reading of it."""
    with zipfile.ZipFile(wheel) as z:
        meta = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        for line in z.read(meta).decode().splitlines():
            if line.startswith("License:"):
                return line.split(":", 1)[1].strip()
    return "unknown"


# -- constants ---------------------------------------------------------------------------------------------------
Level = tuple[int, np.ndarray | None, np.ndarray | None]  # (dense size, CSR segments, CSR indices)


def sparsity_levels(sparsity) -> tuple[list[int], list[int], list[Level]]:
    """A flatbuffer ``SparsityParameters`` as plain (traversal order, block map, levels), so densify is testable."""
    import tflite

    order = sparsity.TraversalOrderAsNumpy().tolist()
    block_map = sparsity.BlockMapAsNumpy().tolist() if sparsity.BlockMapLength() else []
    levels: list[Level] = []
    for i in range(sparsity.DimMetadataLength()):
        dm = sparsity.DimMetadata(i)
        if dm.Format() == tflite.DimensionType.DENSE:
            levels.append((dm.DenseSize(), None, None))
        else:
            levels.append((0, _index_vector(dm.ArraySegments(), dm.ArraySegmentsType()),
                           _index_vector(dm.ArrayIndices(), dm.ArrayIndicesType())))
    return order, block_map, levels


def densify(values: np.ndarray, shape: tuple[int, ...], order: list[int], block_map: list[int],
            levels: list[Level]) -> np.ndarray:
    """A TFLite sparse tensor as a dense array: what the graph's ``DENSIFY`` op would compute, done once here.

    Walks the levels in traversal order like TFLite's ``FormatConverter``: a DENSE level (``segments`` None)
    visits all ``size`` indices, a CSR level the ``indices[segments[p]:segments[p + 1]]`` of its parent
    position ``p``. A block level ``k >= rank`` refines dimension ``block_map[k - rank]``, whose index is then
    ``outer * block_size + inner``.
    """
    rank = len(shape)
    block_size = {block_map[k - rank]: levels[k][0] for k in range(rank, len(order))}
    dense = np.zeros(shape, values.dtype)
    coord = [0] * len(order)
    flat = iter(values.reshape(-1))

    def walk(level: int, prev: int) -> None:
        if level == len(order):
            idx = [0] * rank
            for k, dim in enumerate(order):
                if dim < rank:
                    idx[dim] += coord[k] * block_size.get(dim, 1)
                else:
                    idx[block_map[dim - rank]] += coord[k]
            dense[tuple(idx)] = next(flat)
            return
        size, segments, indices = levels[level]
        if segments is None:
            for j in range(size):
                coord[level] = j
                walk(level + 1, prev * size + j)
        else:
            for j in range(int(segments[prev]), int(segments[prev + 1])):
                coord[level] = int(indices[j])
                walk(level + 1, j)

    walk(0, 0)
    return dense


def _index_vector(table, kind: int) -> np.ndarray:
    import tflite

    cls = {tflite.SparseIndexVector.Int32Vector: tflite.Int32Vector,
           tflite.SparseIndexVector.Uint16Vector: tflite.Uint16Vector,
           tflite.SparseIndexVector.Uint8Vector: tflite.Uint8Vector}.get(kind)
    if cls is None:
        raise ConversionError(f"sparse index vector type {kind} is not supported")
    vec = cls()
    vec.Init(table.Bytes, table.Pos)
    return vec.ValuesAsNumpy().astype(np.int64)


# -- the converter ------------------------------------------------------------------------------------------------
class Converter:
    """One TFLite subgraph -> ONNX nodes; tensors keyed by their TFLite index."""

    def __init__(self, data: bytes) -> None:
        import tflite

        self.tfl = tflite
        self.data = data
        self.model = tflite.Model.GetRootAsModel(data, 0)
        if self.model.SubgraphsLength() != 1:
            raise ConversionError(f"expected one subgraph, the model has {self.model.SubgraphsLength()}")
        self.graph = self.model.Subgraphs(0)
        self.opnames = {v: k for k, v in vars(tflite.BuiltinOperator).items() if not k.startswith("_")}
        self.nodes: list = []
        self.initializers: list = []
        self.consts: dict[int, np.ndarray] = {}  # folded constants, TFLite layout
        self.values: dict[tuple[int, str], str] = {}  # (tensor, "nchw" | "native") -> ONNX value name
        self._uid = 0
        self.op_counts: dict[str, int] = {}

    # tensors
    def tensor(self, i: int):
        return self.graph.Tensors(i)

    def shape(self, i: int) -> tuple[int, ...]:
        t = self.tensor(i)
        return tuple(int(d) for d in t.ShapeAsNumpy()) if t.ShapeLength() else ()

    def buffer(self, i: int) -> np.ndarray | None:
        t = self.tensor(i)
        buf = self.model.Buffers(t.Buffer())
        if buf.DataLength():
            raw = buf.DataAsNumpy().tobytes()
        elif hasattr(buf, "Offset") and buf.Offset() > 1:  # large models keep buffers after the flatbuffer
            raw = self.data[buf.Offset(): buf.Offset() + buf.Size()]
        else:
            return None
        dtype = DTYPES.get(t.Type())
        if dtype is None:
            raise ConversionError(f"tensor {t.Name().decode()} has unsupported type {t.Type()}")
        values = np.frombuffer(raw, dtype)
        if t.Sparsity() is not None:
            return densify(values, self.shape(i), *sparsity_levels(t.Sparsity()))
        return values.reshape(self.shape(i))

    def const(self, i: int) -> np.ndarray | None:
        if i not in self.consts:
            value = self.buffer(i)
            if value is None:
                return None
            self.consts[i] = value
        return self.consts[i]

    def name(self, hint: str) -> str:
        self._uid += 1
        return f"{hint}_{self._uid}"

    def initializer(self, value: np.ndarray, hint: str) -> str:
        """A constant; float32 weights that are exact in float16 (all of BlazePose's) are stored as float16 + Cast.

        Halves the file; onnxruntime folds the Cast at load, so the numbers and the speed are unchanged.
        """
        from onnx import TensorProto, numpy_helper

        name = self.name(hint)
        value = np.ascontiguousarray(value)
        if value.dtype == np.float32 and value.size >= 64 and np.array_equal(value.astype(np.float16), value):
            self.initializers.append(numpy_helper.from_array(value.astype(np.float16), name + "_fp16"))
            self.node_named("Cast", [name + "_fp16"], name, to=TensorProto.FLOAT)
        else:
            self.initializers.append(numpy_helper.from_array(value, name))
        return name

    def node_named(self, op: str, inputs: list[str], out: str, **attrs) -> None:
        from onnx import helper

        self.nodes.append(helper.make_node(op, inputs, [out], name=out, **attrs))

    def node(self, op: str, inputs: list[str], hint: str, **attrs) -> str:
        out = self.name(hint)
        self.node_named(op, inputs, out, **attrs)
        return out

    def value(self, i: int, layout: str = "nchw") -> str:
        """ONNX name of tensor ``i`` in ``layout`` ("nchw" only means something for rank 4), transposing once."""
        rank = len(self.shape(i))
        if rank != 4:
            layout = "native"
        if (i, layout) in self.values:
            return self.values[(i, layout)]
        c = self.const(i)
        if c is not None:
            c = c.astype(np.float32) if c.dtype in (np.float16, np.float32) else c
            name = self.initializer(c.transpose(NHWC_TO_NCHW) if layout == "nchw" else c, "const")
        else:
            other = "native" if layout == "nchw" else "nchw"
            if (i, other) not in self.values:
                raise ConversionError(f"tensor {self.tensor(i).Name().decode()} is used before it is produced")
            perm = NHWC_TO_NCHW if layout == "nchw" else NCHW_TO_NHWC
            name = self.node("Transpose", [self.values[(i, other)]], "transpose", perm=list(perm))
        self.values[(i, layout)] = name
        return name

    def options(self, op, cls_name: str):
        opts = getattr(self.tfl, cls_name)()
        table = op.BuiltinOptions()
        opts.Init(table.Bytes, table.Pos)
        return opts

    # activations and padding
    def activation(self, x: str, fused: int) -> str:
        act = self.tfl.ActivationFunctionType
        if fused == act.NONE:
            return x
        if fused == act.RELU:
            return self.node("Relu", [x], "relu")
        if fused in (act.RELU6, act.RELU_N1_TO_1):
            lo, hi = (0.0, 6.0) if fused == act.RELU6 else (-1.0, 1.0)
            bounds = [self.initializer(np.float32(lo), "lo"), self.initializer(np.float32(hi), "hi")]
            return self.node("Clip", [x, *bounds], "clip")
        if fused == act.TANH:
            return self.node("Tanh", [x], "tanh")
        raise ConversionError(f"fused activation {fused} is not supported")

    def same_pads(self, in_hw: tuple[int, int], k_hw: tuple[int, int], stride: tuple[int, int],
                  dilation: tuple[int, int], padding: int) -> list[int]:
        """TFLite SAME / VALID padding as ONNX explicit pads (TF puts the odd pixel at the end)."""
        if padding == self.tfl.Padding.VALID:
            return [0, 0, 0, 0]
        begin, end = [], []
        for n, k, s, d in zip(in_hw, k_hw, stride, dilation, strict=True):
            total = max((-(-n // s) - 1) * s + (k - 1) * d + 1 - n, 0)
            begin.append(total // 2)
            end.append(total - total // 2)
        return begin + end

    # ops
    def convert(self) -> None:
        handlers: dict[str, Callable] = {
            "CONV_2D": self.conv, "DEPTHWISE_CONV_2D": self.conv, "ADD": self.binary, "SUB": self.binary,
            "MUL": self.binary, "PAD": self.pad, "PADV2": self.pad, "RESHAPE": self.reshape,
            "CONCATENATION": self.concat, "DEPTH_TO_SPACE": self.depth_to_space,
            "RESIZE_BILINEAR": self.resize, "RESIZE_NEAREST_NEIGHBOR": self.resize,
            "MAX_POOL_2D": self.pool, "AVERAGE_POOL_2D": self.pool, "HARD_SWISH": self.unary,
            "LOGISTIC": self.unary, "RELU": self.unary, "RELU6": self.unary, "TANH": self.unary,
        }
        for k in range(self.graph.OperatorsLength()):
            op = self.graph.Operators(k)
            code = self.model.OperatorCodes(op.OpcodeIndex())
            opname = self.opnames.get(max(code.BuiltinCode(), code.DeprecatedBuiltinCode()), "CUSTOM")
            self.op_counts[opname] = self.op_counts.get(opname, 0) + 1
            ins = [int(i) for i in op.InputsAsNumpy()]
            outs = [int(i) for i in op.OutputsAsNumpy()]
            if opname in ("DEQUANTIZE", "DENSIFY"):
                self.fold(opname, ins[0], outs[0])
                continue
            if opname not in handlers:
                raise ConversionError(f"operator {opname} (#{k}) is not supported by this converter")
            handlers[opname](opname, op, ins, outs)

    def fold(self, opname: str, src: int, dst: int) -> None:
        value = self.const(src)
        if value is None:
            raise ConversionError(f"{opname} of a non-constant tensor is not supported")
        if opname == "DEQUANTIZE" and value.dtype != np.float16:
            q = self.tensor(src).Quantization()
            scale, zero = q.ScaleAsNumpy().astype(np.float32), q.ZeroPointAsNumpy().astype(np.float32)
            if scale.size > 1:  # per-channel along quantized_dimension
                bshape = [1] * value.ndim
                bshape[q.QuantizedDimension()] = -1
                scale, zero = scale.reshape(bshape), zero.reshape(bshape)
            value = (value.astype(np.float32) - zero) * scale
        self.consts[dst] = value.astype(np.float32) if opname == "DEQUANTIZE" else value

    def conv(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        depthwise = opname == "DEPTHWISE_CONV_2D"
        o = self.options(op, "DepthwiseConv2DOptions" if depthwise else "Conv2DOptions")
        w = self.const(ins[1])
        if w is None:
            raise ConversionError(f"{opname} with non-constant weights is not supported")
        w = w.astype(np.float32)
        in_shape = self.shape(ins[0])
        # TFLite OHWI -> ONNX OIHW; depthwise [1, H, W, C*M] -> [C*M, 1, H, W] with group = C
        weight = w.transpose(3, 0, 1, 2) if depthwise else w.transpose(0, 3, 1, 2)
        stride, dilation = (o.StrideH(), o.StrideW()), (o.DilationHFactor(), o.DilationWFactor())
        pads = self.same_pads(in_shape[1:3], w.shape[1:3], stride, dilation, o.Padding())
        inputs = [self.value(ins[0]), self.initializer(weight, "weight")]
        if len(ins) > 2 and ins[2] >= 0:
            inputs.append(self.initializer(self.const(ins[2]).astype(np.float32), "bias"))
        y = self.node("Conv", inputs, "conv", kernel_shape=list(w.shape[1:3]), strides=list(stride),
                      dilations=list(dilation), pads=pads, group=in_shape[3] if depthwise else 1)
        self.values[(outs[0], "nchw")] = self.activation(y, o.FusedActivationFunction())

    def binary(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        o = self.options(op, {"ADD": "AddOptions", "SUB": "SubOptions", "MUL": "MulOptions"}[opname])
        rank = len(self.shape(outs[0]))
        args = []
        for i in ins:
            c = self.const(i)
            if c is not None and rank == 4 and c.ndim < 4:  # broadcast over NHWC's last axis -> NCHW's axis 1
                c = np.asarray(c, np.float32).reshape((1,) * (4 - c.ndim) + c.shape).transpose(NHWC_TO_NCHW)
                args.append(self.initializer(c, "const"))
            else:
                args.append(self.value(i))
        y = self.node({"ADD": "Add", "SUB": "Sub", "MUL": "Mul"}[opname], args, opname.lower())
        self.values[(outs[0], "nchw" if rank == 4 else "native")] = self.activation(y, o.FusedActivationFunction())

    def unary(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        rank = len(self.shape(outs[0]))
        x = self.value(ins[0])
        if opname == "RELU6":
            y = self.activation(x, self.tfl.ActivationFunctionType.RELU6)
        else:  # HardSwish is x * relu6(x + 3) / 6, as TFLite defines HARD_SWISH
            y = self.node({"HARD_SWISH": "HardSwish", "LOGISTIC": "Sigmoid", "RELU": "Relu", "TANH": "Tanh"}[opname],
                          [x], opname.lower())
        self.values[(outs[0], "nchw" if rank == 4 else "native")] = y

    def pad(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        p = self.const(ins[1])
        if p is None:
            raise ConversionError("PAD with non-constant paddings is not supported")
        p = np.asarray(p, np.int64).reshape(-1, 2)
        if len(p) == 4:
            p = p[list(NHWC_TO_NCHW)]
        inputs = [self.value(ins[0]), self.initializer(np.concatenate([p[:, 0], p[:, 1]]), "pads")]
        if opname == "PADV2" and len(ins) > 2:
            inputs.append(self.initializer(np.asarray(self.const(ins[2]), np.float32).reshape(()), "pad_value"))
        self.values[(outs[0], "nchw" if len(p) == 4 else "native")] = self.node("Pad", inputs, "pad")

    def reshape(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        shape = np.asarray(self.shape(outs[0]), np.int64)
        y = self.node("Reshape", [self.value(ins[0], "native"), self.initializer(shape, "shape")], "reshape")
        self.values[(outs[0], "native")] = y

    def concat(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        o = self.options(op, "ConcatenationOptions")
        rank = len(self.shape(outs[0]))
        axis = o.Axis() % rank
        if rank == 4:
            axis = NHWC_TO_NCHW.index(axis)
        y = self.node("Concat", [self.value(i) for i in ins], "concat", axis=axis)
        self.values[(outs[0], "nchw" if rank == 4 else "native")] = self.activation(y, o.FusedActivationFunction())

    def depth_to_space(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        o = self.options(op, "DepthToSpaceOptions")  # TF's NHWC order is ONNX's DCR mode on NCHW
        self.values[(outs[0], "nchw")] = self.node("DepthToSpace", [self.value(ins[0])], "d2s",
                                                   blocksize=o.BlockSize(), mode="DCR")

    def resize(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        bilinear = opname == "RESIZE_BILINEAR"
        o = self.options(op, "ResizeBilinearOptions" if bilinear else "ResizeNearestNeighborOptions")
        n, _, _, c = self.shape(ins[0])
        h, w = (int(v) for v in self.const(ins[1]))
        if o.AlignCorners():
            mode = "align_corners"
        elif o.HalfPixelCenters():
            mode = "half_pixel" if bilinear else "tf_half_pixel_for_nn"
        else:
            mode = "asymmetric"
        attrs = {"mode": "linear" if bilinear else "nearest", "coordinate_transformation_mode": mode}
        if not bilinear:
            attrs["nearest_mode"] = "round_prefer_ceil" if o.AlignCorners() else "floor"
        sizes = self.initializer(np.array([n, c, h, w], np.int64), "sizes")
        self.values[(outs[0], "nchw")] = self.node("Resize", [self.value(ins[0]), "", "", sizes], "resize", **attrs)

    def pool(self, opname: str, op, ins: list[int], outs: list[int]) -> None:
        o = self.options(op, "Pool2DOptions")
        k, s = (o.FilterHeight(), o.FilterWidth()), (o.StrideH(), o.StrideW())
        pads = self.same_pads(self.shape(ins[0])[1:3], k, s, (1, 1), o.Padding())
        y = self.node("MaxPool" if opname == "MAX_POOL_2D" else "AveragePool", [self.value(ins[0])], "pool",
                      kernel_shape=list(k), strides=list(s), pads=pads)
        self.values[(outs[0], "nchw")] = self.activation(y, o.FusedActivationFunction())


def convert(data: bytes, metadata: dict[str, str]):
    """``pose_detection.tflite`` bytes -> an ``onnx.ModelProto`` (input ``images``, outputs regressors, scores)."""
    import onnx
    from onnx import TensorProto, helper

    cv = Converter(data)
    g = cv.graph
    if g.InputsLength() != 1:
        raise ConversionError(f"expected one input, the model has {g.InputsLength()}")
    src = int(g.Inputs(0))
    n, h, w, c = cv.shape(src)
    # images in [0, 1] (NCHW RGB, the project's convention) -> the model's [-1, 1]
    x = cv.node("Mul", ["images", cv.initializer(np.float32(2.0), "two")], "scale")
    cv.values[(src, "nchw")] = cv.node("Sub", [x, cv.initializer(np.float32(1.0), "one")], "normalised")
    cv.convert()
    outputs = []
    for k in range(g.OutputsLength()):
        i = int(g.Outputs(k))
        shape = cv.shape(i)
        name = "scores" if shape[-1] == 1 else "regressors"
        cv.nodes.append(helper.make_node("Identity", [cv.value(i, "native")], [name], name=name))
        outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, list(shape)))
    graph = helper.make_graph(cv.nodes, "blazepose_person_detector",
                              [helper.make_tensor_value_info("images", TensorProto.FLOAT, [n, c, h, w])],
                              outputs, initializer=cv.initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="target-tracker models.training.convert_tflite")
    model.ir_version = 8
    meta = dict(metadata)
    meta["imgsz"] = str([h, w])
    meta["tflite_ops"] = str(dict(sorted(cv.op_counts.items())))
    helper.set_model_props(model, meta)
    onnx.checker.check_model(model, full_check=True)
    return model


# -- checking -----------------------------------------------------------------------------------------------------
def reference_interpreter(data: bytes):
    """A TFLite interpreter for the check (build-time only), or None when neither wheel is installed."""
    for module in ("ai_edge_litert.interpreter", "tflite_runtime.interpreter"):
        try:
            mod = __import__(module, fromlist=["Interpreter"])
        except ImportError:
            continue
        it = mod.Interpreter(model_content=data)
        it.allocate_tensors()
        return it
    return None


def check_inputs(count: int, seed: int = 0) -> list[np.ndarray]:
    """[1, 3, 224, 224] images in [0, 1]: uniform noise, smooth noise and, if scikit-image is there, a photo."""
    import cv2

    rng = np.random.default_rng(seed)
    images = [rng.random((1, 3, 224, 224), dtype=np.float32) for _ in range(count)]
    smooth = cv2.resize(rng.random((14, 14, 3), dtype=np.float32), (224, 224), interpolation=cv2.INTER_CUBIC)
    images.append(np.clip(smooth, 0, 1).transpose(2, 0, 1)[None].copy())
    try:
        from skimage import data as skdata

        photo = cv2.resize(skdata.astronaut(), (224, 224), interpolation=cv2.INTER_AREA)
        images.append(photo.transpose(2, 0, 1)[None].astype(np.float32) / 255)
    except ImportError:
        pass
    return images


def check(onnx_path: Path, data: bytes, count: int = 8) -> dict[str, float] | None:
    """Max |ONNX - TFLite| per output over ``check_inputs``; None (after finiteness checks) with no interpreter."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    names = [o.name for o in sess.get_outputs()]
    it = reference_interpreter(data)
    worst = dict.fromkeys(names, 0.0)
    for x in check_inputs(count):
        got = dict(zip(names, sess.run(names, {"images": x}), strict=True))
        for name, value in got.items():
            if not np.isfinite(value).all():
                raise ConversionError(f"{name}: non-finite output")
        if it is None:
            continue
        it.set_tensor(it.get_input_details()[0]["index"], (x.transpose(0, 2, 3, 1) * 2 - 1).astype(np.float32))
        it.invoke()
        for d in it.get_output_details():
            ref = it.get_tensor(d["index"])
            name = "scores" if ref.shape[-1] == 1 else "regressors"
            worst[name] = max(worst[name], float(np.abs(got[name] - ref).max()))
    return worst if it is not None else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wheel", type=Path, help="mediapipe wheel (pip-downloaded into a temp dir when omitted)")
    ap.add_argument("--version", default=MEDIAPIPE_VERSION, help="mediapipe version to download")
    ap.add_argument("--out", type=Path, default=Path("models/person_blazepose.onnx"))
    ap.add_argument("--tolerance", type=float, default=2e-3, help="max |ONNX - TFLite| accepted")
    ap.add_argument("--require-reference", action="store_true", help="fail when no TFLite interpreter is installed")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        wheel = args.wheel or download_wheel(Path(tmp), args.version)
        data = read_member(wheel, MEMBER)
        meta = {
            "description": "BlazePose person (pose) detector from MediaPipe, converted to ONNX",
            "source": f"{wheel.name} :: {MEMBER}",
            "source_wheel_sha256": sha256(wheel),
            "source_tflite_sha256": hashlib.sha256(data).hexdigest(),
            "license": f"Apache-2.0 (MediaPipe; the wheel states: {wheel_licence(wheel)})",
            "copyright": "Copyright The MediaPipe Authors",
            "input": "images [1, 3, 224, 224] RGB in [0, 1], letterboxed; mapped to [-1, 1] inside the graph",
            "outputs": "regressors [1, 2254, 12] (cx, cy, w, h, 4 keypoints x, y; input pixels from the anchor), "
                       "scores [1, 2254, 1] (logits)",
            "anchors": "2254",
            "names": "{0: 'person'}",
            "converter": "models/training/convert_tflite.py",
        }
        model = convert(data, meta)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_bytes(model.SerializeToString())
        print(f"wrote {args.out} ({args.out.stat().st_size / 1e6:.2f} MB) from {wheel.name} "
              f"(sha256 {meta['source_wheel_sha256']})")
        print("tflite ops: " + next(p.value for p in model.metadata_props if p.key == "tflite_ops"))
        worst = check(args.out, data)
    if worst is None:
        print("no TFLite interpreter installed (pip install ai-edge-litert): outputs finite and shaped, not compared")
        return 1 if args.require_reference else 0
    print("max |ONNX - TFLite|: " + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))
    if max(worst.values()) > args.tolerance:
        print(f"FAIL: above the tolerance {args.tolerance}")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
