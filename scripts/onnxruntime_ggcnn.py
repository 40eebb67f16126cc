#!/usr/bin/env python3
"""Needs: Python 3.11+, numpy, onnxruntime, and onnx (used to make a fixed input shape dynamic).

Times onnxruntime (CPU) running GG-CNN (../shared/models/ggcnn_cornell.onnx) on frames of given
sizes, by default on one thread, after checking its outputs on the 300x300 window against
ggcnn_reference.npz. The network is fully convolutional and gives an HxW output for an HxW input
when H and W are multiples of 12, so other sizes are zero-padded bottom/right up to the next
multiple of 12 and the padded size is reported.
Usage: python3 scripts/onnxruntime_ggcnn.py [--sizes 300x300,640x480] [--runs 20] [--json OUT]"""
import argparse
import json
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_MODEL = REPO / ".." / "shared" / "models" / "ggcnn_cornell.onnx"
HEADS = ("pos", "cos", "sin", "width")
MULTIPLE = 12


def parse_sizes(text):
    sizes = []
    for item in text.split(","):
        parts = item.strip().lower().split("x")
        if len(parts) != 2 or not all(p.isdigit() and int(p) > 0 for p in parts):
            raise argparse.ArgumentTypeError(
                f"bad size {item.strip()!r}: expected WIDTHxHEIGHT with positive integers, e.g. 640x480")
        sizes.append((int(parts[0]), int(parts[1])))
    return sizes


def count(minimum):
    def parse(text):
        if not text.isdigit() or int(text) < minimum:
            raise argparse.ArgumentTypeError(f"bad value {text!r}: expected an integer >= {minimum}")
        return int(text)
    return parse


def round_up(n):
    return -(-n // MULTIPLE) * MULTIPLE


def dynamic_model_bytes(path):
    """The model's bytes, with fixed input height/width made symbolic and output shapes cleared."""
    import onnx
    model = onnx.load(str(path))
    inputs = [i for i in model.graph.input if i.name not in {t.name for t in model.graph.initializer}]
    if len(inputs) != 1:
        sys.exit(f"error: {path}: expected one input, found {len(inputs)}")
    dims = inputs[0].type.tensor_type.shape.dim
    original = [d.dim_param or d.dim_value for d in dims]
    if len(dims) != 4:
        sys.exit(f"error: {path}: expected a 4-D NCHW input, found shape {original}")
    for dim, name in ((dims[2], "height"), (dims[3], "width")):
        if dim.HasField("dim_value"):
            dim.ClearField("dim_value")
            dim.dim_param = name
    del model.graph.value_info[:]
    for out in model.graph.output:
        out.type.tensor_type.ClearField("shape")
    return model.SerializeToString(), inputs[0].name, original


def main():
    ap = argparse.ArgumentParser(description="Time onnxruntime running GG-CNN.")
    ap.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="ONNX file (default: %(default)s)")
    ap.add_argument("--reference", type=Path, default=None,
                    help="reference .npz (default: ggcnn_reference.npz next to the model)")
    ap.add_argument("--sizes", type=parse_sizes, default=parse_sizes("300x300,640x480,1280x720"),
                    help="comma-separated WIDTHxHEIGHT list (default: 300x300,640x480,1280x720)")
    ap.add_argument("--runs", type=count(1), default=20, help="timed runs per size (default 20)")
    ap.add_argument("--warmup", type=count(0), default=3, help="untimed runs per size (default 3)")
    ap.add_argument("--threads", type=count(1), default=1, help="intra- and inter-op threads (default 1)")
    ap.add_argument("--json", type=Path, default=None, help="also write the results to this JSON file")
    args = ap.parse_args()

    try:
        import numpy as np
        import onnxruntime as ort
    except ImportError as e:
        sys.exit(f"error: {e.name} is not installed (pip install onnxruntime numpy onnx)")
    model_path = args.model.resolve()
    ref_path = (args.reference or model_path.parent / "ggcnn_reference.npz").resolve()
    if args.json and not args.json.resolve().parent.is_dir():
        sys.exit(f"error: --json {args.json}: no such directory {args.json.resolve().parent}")
    if not model_path.is_file():
        sys.exit(f"error: no such model file: {model_path}")
    try:
        model_bytes, input_name, original_shape = dynamic_model_bytes(model_path)
    except ImportError:
        sys.exit("error: the onnx package is not installed (pip install onnx)")
    except Exception as e:
        sys.exit(f"error: cannot read {model_path} as an ONNX model: {e}")
    if not ref_path.is_file():
        sys.exit(f"error: no such reference file: {ref_path}")

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = args.threads
    opts.inter_op_num_threads = args.threads
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    try:
        sess = ort.InferenceSession(model_bytes, opts, providers=["CPUExecutionProvider"])
    except Exception as e:
        sys.exit(f"error: onnxruntime refused the model with a symbolic input height/width: {e}")
    out_names = [o.name for o in sess.get_outputs()]
    print(f"model {model_path}: input {input_name} {original_shape} (height/width made symbolic), "
          f"outputs {out_names}")

    def run(x):
        try:
            outs = sess.run(None, {input_name: x})
        except Exception as e:
            sys.exit(f"error: onnxruntime failed on input shape {list(x.shape)}; the model may not "
                     f"accept dynamic shapes: {e}")
        for name, o in zip(out_names, outs):
            if o.shape[-2:] != x.shape[-2:]:
                sys.exit(f"error: output {name} has shape {list(o.shape)} for input {list(x.shape)}; "
                         f"expected the input's height and width")
        return dict(zip(out_names, outs))

    ref = np.load(ref_path)
    missing = [k for k in ("input",) + HEADS if k not in ref.files]
    if missing:
        sys.exit(f"error: {ref_path} lacks arrays {missing} (has {ref.files})")
    h, w = ref["input"].shape[-2:]
    got = run(ref["input"].astype(np.float32).reshape(1, 1, h, w))
    diffs = {}
    for k in HEADS:
        if k not in got:
            sys.exit(f"error: the model has no output named {k!r}")
        diffs[k] = float(np.max(np.abs(got[k].reshape(h, w) - ref[k].reshape(h, w))))
    print(f"reference {w}x{h} max abs diff: " + ", ".join(f"{k} {v:.3g}" for k, v in diffs.items()))

    rng = np.random.default_rng(0)
    results = []
    for width, height in args.sizes:
        ph, pw = round_up(height), round_up(width)
        x = np.zeros((1, 1, ph, pw), dtype=np.float32)
        x[0, 0, :height, :width] = np.clip(rng.standard_normal((height, width)), -1.0, 1.0)
        for _ in range(args.warmup):
            run(x)
        times = []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            run(x)
            times.append(time.perf_counter() - t0)
        r = {"width": width, "height": height, "padded_width": pw, "padded_height": ph,
             "median_ms": statistics.median(times) * 1e3, "min_ms": min(times) * 1e3,
             "mean_ms": statistics.fmean(times) * 1e3, "runs": args.runs}
        results.append(r)
        padded = f" (padded {pw}x{ph})" if (pw, ph) != (width, height) else ""
        plural = "thread" if args.threads == 1 else "threads"
        print(f"onnxruntime {width}x{height}{padded}: median {r['median_ms']:.1f} ms, "
              f"min {r['min_ms']:.1f} ms, mean {r['mean_ms']:.1f} ms, {args.threads} {plural}")

    if args.json:
        report = {"onnxruntime_version": ort.__version__, "threads": args.threads,
                  "model": str(model_path), "warmup": args.warmup, "results": results,
                  "reference_max_abs_diff": diffs}
        try:
            args.json.write_text(json.dumps(report, indent=2) + "\n")
        except OSError as e:
            sys.exit(f"error: cannot write {args.json}: {e}")


if __name__ == "__main__":
    main()
