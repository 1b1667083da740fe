"""Run records: a resume's truncate leaves no step twice in the JSONL, the CSV and TensorBoard."""

import glob
import json
import struct

from tensorboardX.proto import event_pb2

from agents.host.rundir.metrics import RunLogger


def _events(path):
    """The Event protos of one TensorBoard event file (TFRecord: length, crc, data, crc)."""
    out, data = [], open(path, "rb").read()
    i = 0
    while i < len(data):
        (n,) = struct.unpack("<Q", data[i : i + 8])
        ev = event_pb2.Event()
        ev.ParseFromString(data[i + 12 : i + 12 + n])
        out.append(ev)
        i += 12 + n + 4
    return out


def _visible(run_dir):
    """(step, tag) pairs as TensorBoard shows them: a START session log at step s purges every earlier-written
    event with step >= s."""
    seen = []
    for path in sorted(glob.glob(f"{run_dir}/tb/events.*")):
        for ev in _events(path):
            if ev.HasField("session_log") and ev.session_log.status == event_pb2.SessionLog.START:
                seen = [(s, t) for s, t in seen if s < ev.step]
            for v in ev.summary.value:
                seen.append((ev.step, v.tag))
    return seen


def test_truncate_purges_tensorboard_steps_past_the_checkpoint(tmp_path):
    d = str(tmp_path)
    log = RunLogger(d, tensorboard=True)
    for chunk in (1, 2, 3):  # a run that crashed after chunk 3, its last checkpoint at chunk 1
        log.write({"chunk": chunk, "env_steps": 100 * chunk, "eval_success_mean": 0.1 * chunk})
    log.close()
    log = RunLogger(d, tensorboard=True)  # the resume
    log.truncate(1)
    for chunk in (2, 3):
        log.write({"chunk": chunk, "env_steps": 100 * chunk, "eval_success_mean": 0.5})
    log.close()
    recs = [json.loads(line) for line in open(tmp_path / "metrics.jsonl")]
    assert [r["chunk"] for r in recs] == [1, 2, 3]
    shown = [(s, t) for s, t in _visible(d) if t == "eval_success_mean"]
    assert sorted(shown) == [(100, "eval_success_mean"), (200, "eval_success_mean"), (300, "eval_success_mean")], shown
    assert len(glob.glob(f"{d}/tb/events.*")) >= 2  # the earlier file still holds steps 200 and 300, purged


def test_tensorboard_is_imported_while_the_programs_compile(tmp_path):
    """Where PyTorch is not installed a RunLogger with TensorBoard imports tensorboardX in a thread from the start
    (the runner makes it before compiling), none without; records write as before."""
    log = RunLogger(str(tmp_path / "a"), tensorboard=True)
    assert log._tb_import.ident is not None
    log._tb_import.join(60)
    log.write({"chunk": 1, "env_steps": 100, "eval_success_mean": 0.5})
    log.close()
    assert sorted(t for _, t in _visible(str(tmp_path / "a"))) == ["chunk", "eval_success_mean"]
    assert RunLogger(str(tmp_path / "b"), tensorboard=False)._tb_import is None


_FAKE_TORCH_RUN = """
import os, sys
from agents.host.rundir.metrics import RunLogger
log = RunLogger(sys.argv[1], tensorboard=True)
assert log._tb_import is None  # imported at once, PyTorch hidden
log.write({"chunk": 1, "env_steps": 100, "eval_success_mean": 0.5})
log.close()
print("torch imported:", "torch" in sys.modules, os.path.exists(os.environ["FAKE_TORCH_MARK"]))
"""


def test_tensorboard_is_imported_without_pytorch_where_it_is_installed(tmp_path):
    """tensorboardX's writer imports PyTorch where it is installed (5-6 s on the GPU image, for torch tensors the
    logger never passes): with a stand-in ``torch`` package on the path, a RunLogger's TensorBoard records write and
    that package is never imported; an import of it after the logger's still works."""
    import os
    import subprocess
    import sys

    fake = tmp_path / "site" / "torch"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text(
        "import os\nopen(os.environ['FAKE_TORCH_MARK'], 'w').write('imported')\nTensor = type('Tensor', (), {})\n"
    )
    env = dict(os.environ, FAKE_TORCH_MARK=str(tmp_path / "mark"))
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path / "site"), env.get("PYTHONPATH", "")])
    code = _FAKE_TORCH_RUN + "import torch; print('later import:', torch.Tensor.__name__)\n"
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "run")], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "torch imported: False False" in out.stdout, out.stdout
    assert "later import: Tensor" in out.stdout, out.stdout
    assert sorted(t for _, t in _visible(str(tmp_path / "run"))) == ["chunk", "eval_success_mean"]
