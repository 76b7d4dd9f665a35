"""Writers for the three export formats (see the package docstring)."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.errors import UserError
from agilequad.evaluation.pilot import Pilot
from agilequad.files import atomic_write_bytes

FORMATS = {"npz": ".npz", "c": ".h", "onnx": ".onnx", "crazyflie": ".c"}

OUTPUTS = {
    "thrust": ("thrusts", "4 thrusts in newtons, order FR, RL, FL, RR"),
    "ctbr": ("ctbr", "collective thrust in newtons, then body rates p, q, r in rad/s about body x, y, z"),
    "command": (
        "commands",
        "4 normalised motor commands in [0, 1], order FR, RL, FL, RR (the airframe's thrust curve makes them thrust)",
    ),
}
"""Per action mode: the output's name (ONNX output, C argument) and what it holds."""


def output_of(arrays: dict[str, Any]) -> tuple[str, str]:
    return OUTPUTS[json.loads(str(arrays["meta"])).get("action_mode", "thrust")]


def policy_arrays(pilot: Pilot) -> dict[str, Any]:
    """The pilot as arrays: the normalisation statistics in float64, the layers (weight (out, in),
    bias; the trained float32 values) and the action map ``low + (a + 1) * action_scale``. The npz
    and ONNX pilots compute in float64 as the package pilot does; the C header's network runs in
    float32, its normalisation in double (a steep network turns float32 rounding of its input
    into tens of micronewtons)."""
    state = {k: v.detach().cpu().numpy() for k, v in pilot.policy.state_dict().items()}
    linear = sorted(k for k in state if k.startswith("mlp_extractor.policy_net.") and k.endswith(".weight"))
    names = [k[: -len(".weight")] for k in linear] + ["action_net.0"]
    if pilot.clips:
        raise UserError("this pilot acts in the env's units (an imported plain-SB3 model); only pilots that act "
                        "in [-1, 1] can be exported")  # fmt: skip
    if "action_net.0.weight" not in state:
        algo = (pilot.meta.get("config") or {}).get("algo", "ppo").upper()
        raise UserError(f"only BoundedMeanPolicy pilots (agilequad's PPO profiles) can be exported; this is a {algo} "
                        f"pilot with {type(pilot.policy).__name__}")  # fmt: skip
    if pilot._norm is None:
        mean, std, clip = np.zeros(pilot.obs_dim), np.ones(pilot.obs_dim), np.inf
    else:
        mean, std, clip = pilot._norm
    out: dict[str, Any] = {
        "obs_mean": np.asarray(mean, np.float64),
        "obs_std": np.asarray(std, np.float64),
        "clip_obs": np.float64(clip),
        "action_low": np.asarray(pilot.action_low, np.float64),
        "action_scale": np.asarray(0.5 * (pilot.action_high - pilot.action_low), np.float64),
        "n_layers": np.int64(len(names)),
    }
    for k, name in enumerate(names):
        out[f"w{k}"] = state[f"{name}.weight"].astype(np.float32)
        out[f"b{k}"] = state[f"{name}.bias"].astype(np.float32)
    meta = {"task": pilot.task, "env_kwargs": pilot.env_kwargs, "obs_dim": pilot.obs_dim,
            "action_mode": pilot.action_mode, "output": OUTPUTS[pilot.action_mode][1]}  # fmt: skip
    if pilot.action_mode == "thrust":
        meta.update(action_order=["FR", "RL", "FL", "RR"], units="thrusts in newtons")
    out["meta"] = np.array(json.dumps(meta))
    return out


def _npz(arrays: dict[str, Any]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _floats(values: np.ndarray, dtype=np.float32) -> str:
    """C literals of ``values``: float (``f`` suffix) or double, each exactly the stored value."""
    flat = np.asarray(values, dtype).ravel()
    suffix = "f" if dtype == np.float32 else ""
    return ",\n    ".join(", ".join(f"{v!r}{suffix}" for v in flat[i : i + 6].tolist()) for i in range(0, flat.size, 6))


def _c_header(arrays: dict[str, Any]) -> bytes:
    """One C99 header: const float weights and ``void agilequad_policy(const float *obs, float *thrusts)``
    (``float *ctbr`` for a ctbr pilot).

    No allocation (static scratch buffers: not re-entrant), no libm beyond tanhf."""
    n = int(arrays["n_layers"])
    out_name, out_text = output_of(arrays)
    widths = [arrays["w0"].shape[1]] + [arrays[f"w{k}"].shape[0] for k in range(n)]
    meta = json.loads(str(arrays["meta"]))
    lines = [
        "/* agilequad pilot, exported by `agilequad export --format c` (C99).",
        f" * task: {meta['task']}; env options: {json.dumps(meta['env_kwargs'])}",
        f" * input: the raw observation, {widths[0]} floats, as the env gives it (docs/conventions.md)",
        f" * output: {out_text}",
        " * no allocation; static scratch buffers (not re-entrant); uses tanhf from <math.h> only */",
        "#ifndef AGILEQUAD_POLICY_H", "#define AGILEQUAD_POLICY_H", "#include <math.h>", "",
        f"#define AGILEQUAD_OBS_DIM {widths[0]}", "#define AGILEQUAD_ACT_DIM 4", "",
        "/* the observation is normalised in double, then rounded once to float for the network */",
        f"static const double agilequad_obs_mean[{widths[0]}] = {{\n    {_floats(arrays['obs_mean'], np.float64)}}};",
        f"static const double agilequad_obs_std[{widths[0]}] = {{\n    {_floats(arrays['obs_std'], np.float64)}}};",
        f"static const double agilequad_clip_obs = {float(arrays['clip_obs'])!r};",
        f"static const float agilequad_action_low[4] = {{{_floats(arrays['action_low'])}}};",
        f"static const float agilequad_action_scale[4] = {{{_floats(arrays['action_scale'])}}};",
    ]  # fmt: skip
    for k in range(n):
        lines.append(
            f"static const float agilequad_w{k}[{widths[k + 1] * widths[k]}] = {{\n    {_floats(arrays[f'w{k}'])}}};"
        )
        lines.append(f"static const float agilequad_b{k}[{widths[k + 1]}] = {{\n    {_floats(arrays[f'b{k}'])}}};")
    width = max(widths)
    lines += [
        "",
        "static void agilequad_dense_tanh(const float *w, const float *b, const float *x, float *y, int n_in, int n_out) {",
        "    for (int i = 0; i < n_out; ++i) {",
        "        float s = b[i];",
        "        for (int j = 0; j < n_in; ++j) s += w[i * n_in + j] * x[j];",
        "        y[i] = tanhf(s);",
        "    }",
        "}",
        "",
        f"static void agilequad_policy(const float *obs, float *{out_name}) {{",
        f"    static float a[{width}], b[{width}];",
        "    for (int j = 0; j < AGILEQUAD_OBS_DIM; ++j) {",
        "        double v = ((double)obs[j] - agilequad_obs_mean[j]) / agilequad_obs_std[j];",
        "        a[j] = (float)(v > agilequad_clip_obs ? agilequad_clip_obs : (v < -agilequad_clip_obs ? -agilequad_clip_obs : v));",
        "    }",
    ]  # fmt: skip
    src, dst = "a", "b"
    for k in range(n):
        lines.append(
            f"    agilequad_dense_tanh(agilequad_w{k}, agilequad_b{k}, {src}, {dst}, {widths[k]}, {widths[k + 1]});"
        )
        src, dst = dst, src
    lines += [
        "    for (int i = 0; i < AGILEQUAD_ACT_DIM; ++i) {",
        f"        float u = {src}[i] > 1.0f ? 1.0f : ({src}[i] < -1.0f ? -1.0f : {src}[i]);",
        f"        {out_name}[i] = (u + 1.0f) * agilequad_action_scale[i] + agilequad_action_low[i];",
        "    }",
        "}",
        "",
        "#endif /* AGILEQUAD_POLICY_H */",
        "",
    ]
    return "\n".join(lines).encode()


def _onnx(arrays: dict[str, Any]) -> bytes:
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    n = int(arrays["n_layers"])
    obs_dim = arrays["w0"].shape[1]
    out_name, out_text = output_of(arrays)
    # Computed in double inside (float32 in and out), as the package pilot computes: onnxruntime's
    # float32 Gemm and Tanh differ from the exact network by ~1e-5 N on a pilot with steep inputs.
    double = np.float64
    inits = [
        numpy_helper.from_array(np.asarray(arrays["obs_mean"], double), "obs_mean"),
        numpy_helper.from_array(np.asarray(arrays["obs_std"], double), "obs_std"),
        numpy_helper.from_array(double(-arrays["clip_obs"]), "clip_lo"),
        numpy_helper.from_array(double(arrays["clip_obs"]), "clip_hi"),
        numpy_helper.from_array(double(-1.0), "one_lo"),
        numpy_helper.from_array(double(1.0), "one_hi"),
        numpy_helper.from_array(np.asarray(arrays["action_scale"], double), "action_scale"),
        numpy_helper.from_array(np.asarray(arrays["action_low"], double), "action_low"),
    ]
    nodes = [
        helper.make_node("Cast", ["observation"], ["observation_d"], to=TensorProto.DOUBLE),
        helper.make_node("Sub", ["observation_d", "obs_mean"], ["centred"]),
        helper.make_node("Div", ["centred", "obs_std"], ["scaled"]),
        helper.make_node("Clip", ["scaled", "clip_lo", "clip_hi"], ["h_in"]),
    ]
    x = "h_in"
    for k in range(n):
        w, b = (np.asarray(arrays[f"{p}{k}"], double) for p in ("w", "b"))
        inits += [numpy_helper.from_array(w, f"w{k}"), numpy_helper.from_array(b, f"b{k}")]
        nodes += [helper.make_node("Gemm", [x, f"w{k}", f"b{k}"], [f"z{k}"], transB=1),
                  helper.make_node("Tanh", [f"z{k}"], [f"h{k}"])]  # fmt: skip
        x = f"h{k}"
    nodes += [
        helper.make_node("Clip", [x, "one_lo", "one_hi"], ["action"]),
        helper.make_node("Add", ["action", "one_hi"], ["shifted"]),
        helper.make_node("Mul", ["shifted", "action_scale"], ["scaled_action"]),
        helper.make_node("Add", ["scaled_action", "action_low"], ["action_d"]),
        helper.make_node("Cast", ["action_d"], [out_name], to=TensorProto.FLOAT),
    ]
    graph = helper.make_graph(
        nodes, "agilequad_pilot",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["N", obs_dim])],
        [helper.make_tensor_value_info(out_name, TensorProto.FLOAT, ["N", 4])],
        inits,
    )  # fmt: skip
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="agilequad")
    model.ir_version = 8
    model.doc_string = f"raw observation in (docs/conventions.md); {out_name} out: {out_text}"
    onnx.checker.check_model(model)
    return model.SerializeToString()


WRITERS = {"npz": _npz, "c": _c_header, "onnx": _onnx}


def export_pilot(pilot: Pilot, fmt: str, out: str | Path) -> Path:
    """Write ``pilot`` as ``fmt`` (npz, c, onnx, crazyflie) to ``out``, atomically; returns the path."""
    if fmt == "crazyflie":
        from agilequad.export.crazyflie import crazyflie_source

        return atomic_write_bytes(out, crazyflie_source(pilot, _c_header(policy_arrays(pilot))))
    if fmt not in WRITERS:
        raise UserError(f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    return atomic_write_bytes(out, WRITERS[fmt](policy_arrays(pilot)))
