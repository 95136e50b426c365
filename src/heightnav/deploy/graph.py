"""Export a trained network as a self-contained graph: ONNX or TorchScript.

The exported model is one recurrent step with the memory made explicit, so any runtime
(onnxruntime, libtorch, TensorRT) can run it without heightnav's Python classes:

* inputs: the network's observation keys in ``obs_keys`` order (float32, masks bool;
  shapes of :func:`heightnav.sim.env.observation_shapes` with a leading batch axis; a
  sub-goal-steered policy also reads ``subgoal`` (B, 2), world frame, which
  :class:`heightnav.deploy.controller.SubgoalProvider` makes on the robot),
  then ``state`` (B, hidden) float32 and ``episode_start`` (B,) bool (True zeroes the
  state before the step, as in training);
* outputs: ``logits`` (B, 9), ``value`` (B,) and ``new_state`` (B, hidden).

The batch axis is dynamic. The policy's scenario (its sensor model: rays, field of
view, padding) and the input names travel inside the file: ONNX ``metadata_props`` or
TorchScript extra files, key ``heightnav``, so :func:`load_graph_policy` can build the
observation exactly as the simulator does.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .runtime import PolicyStep, as_graph_inputs

GRAPH_FORMAT = "heightnav-graph-policy-v1"
FORMATS = ("onnx", "torchscript")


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

    shapes = {**observation_shapes(scenario), **PLANNER_SHAPES}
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


def export_graph(checkpoint: str | Path, path: str | Path, fmt: str | None = None) -> Path:
    """Export the network of ``checkpoint`` to ``path`` as ``fmt`` ('onnx' or
    'torchscript'; default from the suffix: .onnx, else TorchScript)."""
    import torch

    from ..rl.checkpoint import load_checkpoint, load_policy

    path = Path(path)
    fmt = fmt or ("onnx" if path.suffix == ".onnx" else "torchscript")
    if fmt not in FORMATS:
        raise ValueError(f"format={fmt!r}: one of {', '.join(FORMATS)}")
    net, scenario = load_policy(checkpoint)
    net = net.float()
    policy = load_checkpoint(checkpoint)["config"]["policy"]
    module = _step_module(net)
    args = _example_inputs(net, scenario)
    names = [*net.obs_keys, "state", "episode_start"]
    meta = _metadata(net, scenario, policy)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    if fmt == "torchscript":
        with torch.no_grad():
            traced = torch.jit.trace(module, args)
        torch.jit.save(traced, str(tmp), _extra_files={"heightnav": meta})
    else:
        import onnx

        batch = torch.export.Dim("batch", min=1, max=65536)
        dynamic = ({0: batch},) * len(args)
        with torch.no_grad():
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


class GraphPolicy:
    """An exported policy (ONNX via onnxruntime, or TorchScript) with the interface of
    :class:`~heightnav.deploy.export.NumpyHeightPolicy`: ``step`` / ``act`` on NumPy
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
            self.backend = "torchscript"
            import torch

            extra = {"heightnav": ""}
            try:
                self._module = torch.jit.load(str(path), _extra_files=extra)
            except RuntimeError as err:
                raise ValueError(f"{path}: not a TorchScript file ({err})") from None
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
