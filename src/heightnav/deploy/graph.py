"""Export a trained network as a self-contained graph: ONNX or a torch.export program.

The exported model is one recurrent step with the memory made explicit, so any runtime
(onnxruntime, ``torch.export.load``, AOTInductor, TensorRT) can run it without
heightnav's Python classes:

* inputs: the network's observation keys in ``obs_keys`` order (float32, masks bool;
  shapes of :func:`heightnav.sim.env.observation_shapes` with a leading batch axis; a
  sub-goal-steered policy also reads ``subgoal`` (B, 2), world frame, which
  :class:`heightnav.deploy.controller.SubgoalProvider` makes on the robot),
  then ``state`` (B, hidden) float32 and ``episode_start`` (B,) bool (True zeroes the
  state before the step, as in training);
* outputs: ``logits`` (B, 9), ``value`` (B,) and ``new_state`` (B, hidden).

The batch axis is dynamic. The policy's scenario (its sensor model: rays, field of
view, padding) and the input names travel inside the file: ONNX ``metadata_props`` or
the ``.pt2`` archive's extra files, key ``heightnav``, so :class:`GraphPolicy` can build
the observation exactly as the simulator does.

Formats: ``onnx`` (onnxruntime, the ROS node, other languages) and ``pt2`` (an
ExportedProgram, ``torch.export.save``). TorchScript (``.ts``), this module's earlier
second format, is gone: PyTorch 2.16 removed ``torch.jit.trace`` and ``torch.jit.load``.
Such a file is refused with what to export instead.
"""

from __future__ import annotations

import contextlib
import json
import logging
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..policies.runtime import PolicyStep, as_graph_inputs

GRAPH_FORMAT = "heightnav-graph-policy-v1"
SUFFIXES = {"onnx": ".onnx", "pt2": ".pt2"}
FORMATS = tuple(SUFFIXES)
TORCHSCRIPT_SUFFIXES = (".ts", ".torchscript")
_NO_TORCHSCRIPT = ("TorchScript is no longer supported (PyTorch 2.16 removed torch.jit "
                   "tracing and loading): export the checkpoint again with "
                   "'heightnav export CHECKPOINT --format pt2' (torch.export) or "
                   "'--format onnx' (onnxruntime, the ROS node)")


def format_of(path: str | Path, fmt: str | None = None) -> str:
    """The export format: ``fmt`` if given, else from the suffix (.onnx, .pt2)."""
    if fmt == "torchscript" or (fmt is None and Path(path).suffix in TORCHSCRIPT_SUFFIXES):
        raise ValueError(_NO_TORCHSCRIPT)
    if fmt is None:
        by_suffix = {v: k for k, v in SUFFIXES.items()}
        if Path(path).suffix not in by_suffix:
            raise ValueError(f"{path}: cannot tell the format from the suffix; name the "
                             f"file .onnx or .pt2, or give the format ({', '.join(FORMATS)})")
        return by_suffix[Path(path).suffix]
    if fmt not in FORMATS:
        raise ValueError(f"format={fmt!r}: one of {', '.join(FORMATS)}")
    return fmt


def _step_module(net: Any):
    import torch

    keys = tuple(net.obs_keys)

    class PolicyStep(torch.nn.Module):
        """``net.forward`` with positional tensors in and a flat tuple out."""

        def __init__(self) -> None:
            super().__init__()
            self.net = net

        def forward(self, *inputs):
            *obs, state, episode_start = inputs
            out = self.net(dict(zip(keys, obs, strict=True)), state, episode_start)
            return out.logits, out.value, out.state

    return PolicyStep().eval()


def _example_inputs(net: Any, scenario: Any, batch: int = 2) -> tuple:
    import torch

    from ..policies.astar import PLANNER_SHAPES
    from ..sim.env import observation_shapes
    from ..sim.world import build_world

    shapes = {**observation_shapes(build_world(scenario)), **PLANNER_SHAPES}
    args = []
    for key in net.obs_keys:
        shape, dtype = shapes[key]
        args.append(torch.zeros((batch, *shape), dtype=torch.bool if dtype == np.bool_
                                else torch.float32))
    args.append(torch.zeros(batch, net.hidden_size))
    args.append(torch.zeros(batch, dtype=torch.bool))
    return tuple(args)


def _metadata(net: Any, scenario: Any, policy: str) -> str:
    return json.dumps({"format": GRAPH_FORMAT, "policy": policy,
                       "inputs": [*net.obs_keys, "state", "episode_start"],
                       "outputs": ["logits", "value", "new_state"],
                       "hidden_size": net.hidden_size,
                       "subgoal_lookahead": getattr(net, "subgoal_lookahead", 0.0),
                       "scenario": scenario.to_dict()})


@contextlib.contextmanager
def _quiet_onnx_exporter() -> Iterator[None]:
    """Silence two notices of torch's ONNX exporter that say nothing about our graph:
    the torchvision operators it skips registering (we use none), and that the one
    ``batch`` axis shared by every input is named once."""
    log = logging.getLogger("torch.onnx._internal.exporter._registration")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r".*The axis name: \w+ will not be used")
            yield
    finally:
        log.setLevel(level)


def export_graph(checkpoint: str | Path, path: str | Path, fmt: str | None = None) -> Path:
    """Export the network of ``checkpoint`` to ``path`` as ``fmt`` ('onnx' or 'pt2';
    default from the suffix)."""
    import torch

    from ..core.checkpoint import load_checkpoint
    from ..policies.spec import load_policy

    path = Path(path)
    fmt = format_of(path, fmt)
    net, scenario = load_policy(checkpoint)
    net = net.float()
    policy = load_checkpoint(checkpoint)["config"]["policy"]
    module = _step_module(net)
    args = _example_inputs(net, scenario)
    names = [*net.obs_keys, "state", "episode_start"]
    meta = _metadata(net, scenario, policy)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the temp file keeps the suffix: torch.export.save wants a .pt2 name
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    batch = torch.export.Dim("batch", min=1, max=65536)
    dynamic = ({0: batch},) * len(args)
    if fmt == "pt2":
        with torch.no_grad():
            program = torch.export.export(module, args, dynamic_shapes=(dynamic,))
        torch.export.save(program, str(tmp), extra_files={"heightnav": meta})
    else:
        import onnx

        with torch.no_grad(), _quiet_onnx_exporter():
            torch.onnx.export(module, args, str(tmp), input_names=names,
                              output_names=["logits", "value", "new_state"],
                              dynamic_shapes=(dynamic,), dynamo=True, verbose=False)
        model = onnx.load(str(tmp))
        entry = model.metadata_props.add()
        entry.key, entry.value = "heightnav", meta
        onnx.save(model, str(tmp))
    tmp.replace(path)
    # the exporter may have written the weights beside the temp file; onnx.save above
    # embedded them, so that side file is a stray
    side = tmp.with_name(tmp.name + ".data")
    if side.exists():
        side.unlink()
    return path


def _is_torchscript(path: Path) -> bool:
    """A TorchScript archive: a zip holding serialized code (``code/__torch__``) and
    ``constants.pkl``, which a torch.export archive never has."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
    except (zipfile.BadZipFile, OSError):
        return False
    return any("/code/__torch__" in n for n in names) and any(
        n.endswith("/constants.pkl") for n in names)


class GraphPolicy:
    """An exported policy (ONNX via onnxruntime, or a torch.export ``.pt2``) with the
    interface of
    :class:`~heightnav.policies.numpy_height.NumpyHeightPolicy`: ``step`` / ``act`` on NumPy
    observation dicts."""

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such exported policy")
        self.path = path
        if path.suffix == ".onnx":
            self.backend = "onnx"
            import onnxruntime as ort

            opts = ort.SessionOptions()
            opts.intra_op_num_threads = threads
            opts.inter_op_num_threads = 1
            try:
                self._session = ort.InferenceSession(str(path), opts,
                                                     providers=["CPUExecutionProvider"])
            except Exception as err:  # onnxruntime raises its own exception types
                raise ValueError(f"{path}: not a valid ONNX file "
                                 f"({type(err).__name__}: {str(err)[:200]})") from None
            raw = self._session.get_modelmeta().custom_metadata_map.get("heightnav")
        else:
            if path.suffix in TORCHSCRIPT_SUFFIXES or _is_torchscript(path):
                raise ValueError(f"{path}: {_NO_TORCHSCRIPT}")
            self.backend = "pt2"
            import torch

            extra = {"heightnav": ""}
            try:
                program = torch.export.load(str(path), extra_files=extra)
            except Exception as err:  # torch raises assorted types for a foreign file
                raise ValueError(f"{path}: not a torch.export (.pt2) file "
                                 f"({type(err).__name__}: {str(err)[:200]})") from None
            self._module = program.module()
            raw = extra["heightnav"]
        try:
            meta = json.loads(raw)
        except (TypeError, ValueError):
            meta = None
        if not isinstance(meta, dict) or meta.get("format") != GRAPH_FORMAT:
            raise ValueError(f"{path}: not a heightnav exported policy (no metadata)")
        from ..config import ScenarioConfig

        self.meta = meta
        self.obs_keys = tuple(meta["inputs"][:-2])
        self.hidden_size = int(meta["hidden_size"])
        self.subgoal_lookahead = float(meta.get("subgoal_lookahead", 0.0))
        self.scenario = ScenarioConfig.from_dict(meta["scenario"])

    def initial_state(self, batch: int = 1) -> np.ndarray:
        return np.zeros((batch, self.hidden_size), np.float32)

    def step(self, obs: dict[str, np.ndarray], state: np.ndarray,
             episode_start: np.ndarray | bool = False) -> PolicyStep:
        """PolicyStep(logits (B, 9), value (B,), new state (B, hidden)); masks may come
        as bool or integers (a Gymnasium observation), the rest as any float."""
        batch = state.shape[0]
        start = np.array(np.broadcast_to(np.asarray(episode_start, np.bool_), (batch,)))
        inputs = as_graph_inputs(obs, self.obs_keys)
        inputs += [np.ascontiguousarray(state, np.float32), np.ascontiguousarray(start)]
        if self.backend == "onnx":
            names = [i.name for i in self._session.get_inputs()]
            logits, value, new_state = self._session.run(None, dict(zip(names, inputs,
                                                                        strict=True)))
            return PolicyStep(logits, value, new_state)
        import torch

        with torch.no_grad():
            out = self._module(*[torch.from_numpy(a) for a in inputs])
        return PolicyStep(*(o.numpy() for o in out))

    def act(self, obs: dict[str, np.ndarray], state: np.ndarray,
            episode_start: np.ndarray | bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Greedy actions (B,) and the new state."""
        out = self.step(obs, state, episode_start)
        return out.logits.argmax(-1), out.state
