"""docker/: the Dockerfile, compose.yaml and the Ray cluster-launcher YAML parse, and every path and
command they name exists (in the repo, in `mas`'s argparse, in `ray start`'s options). No Docker engine
is needed (none on the test machine)."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest
import yaml

from trainers.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / "docker"
INSTRUCTIONS = {"FROM", "RUN", "CMD", "LABEL", "EXPOSE", "ENV", "ADD", "COPY", "ENTRYPOINT", "VOLUME", "USER",
                "WORKDIR", "ARG", "ONBUILD", "STOPSIGNAL", "HEALTHCHECK", "SHELL"}


def dockerfile() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) of docker/Dockerfile, continuation lines joined, comments dropped."""
    out, pending = [], ""
    for line in (DOCKER / "Dockerfile").read_text().splitlines():
        if not pending and (not line.strip() or line.lstrip().startswith("#")):
            continue
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        text = (pending + line).strip()
        pending = ""
        word, _, rest = text.partition(" ")
        out.append((word.upper(), rest.strip()))
    assert not pending, "Dockerfile ends in a continuation"
    return out


def _defaults(text: str) -> str:
    """Compose/shell variables replaced by their defaults: ${MAS_WORKERS:-4} -> 4."""
    return re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", text)


def check_mas(argv: list[str]) -> None:
    """``mas ...`` parses with mas's own parser, and the config files it names exist."""
    assert argv[0] == "mas"
    args = build_parser().parse_args(argv[1:])
    if getattr(args, "config", None):
        assert (ROOT / args.config).is_file(), args.config


def check_ray_start(argv: list[str]) -> None:
    """``ray start ...`` uses only options ``ray start`` has."""
    from ray.scripts.scripts import start

    assert argv[:2] == ["ray", "start"]
    known = {opt for p in start.params for opt in p.opts}
    for token in argv[2:]:
        if token.startswith("--"):
            assert token.split("=", 1)[0] in known, f"ray start has no option {token}"


def check_command(text: str) -> int:
    """Every `mas`/`ray start` part of a shell command line (split at && and ;); returns how many."""
    whole = shlex.split(_defaults(text))
    if whole[:2] in (["bash", "-c"], ["sh", "-c"]):
        return check_command(whole[2])
    seen = 0
    for part in re.split(r"&&|;", _defaults(text)):
        argv = shlex.split(part)
        if not argv:
            continue
        if argv[0] == "mas":
            check_mas(argv)
            seen += 1
        elif argv[:2] == ["ray", "start"]:
            check_ray_start(argv)
            seen += 1
    return seen


def test_dockerfile_instructions_and_paths():
    steps = dockerfile()
    assert all(word in INSTRUCTIONS for word, _ in steps), [w for w, _ in steps if w not in INSTRUCTIONS]
    assert steps[0][0] == "FROM"
    runs = [rest for word, rest in steps if word == "RUN"]
    torch = next(i for i, r in enumerate(runs) if "pip install" in r and "torch==2.13.0" in r)
    project = next(i for i, r in enumerate(runs) if re.search(r"pip install (\S+ )*\.($|\s)", r))
    assert torch < project, "torch must be installed before the project"
    copies = [shlex.split(rest) for word, rest in steps if word == "COPY"]
    assert copies
    for argv in copies:
        for src in [a for a in argv[:-1] if not a.startswith("--")]:
            assert (ROOT / src).exists(), f"COPY source {src} is not in the repo (build context: repo root)"
    needed = {"pyproject.toml", "mas", "envs", "trainers", "configs"}
    assert needed <= {src for argv in copies for src in argv[:-1]}
    cmd = json.loads(next(rest for word, rest in steps if word == "CMD"))
    assert cmd[0] == "mas"
    import tomllib

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert "mas" in scripts
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(cmd[1:])
    assert exc.value.code == 0  # mas --help


def test_compose_file():
    doc = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    services = doc["services"]
    assert {"ray-head", "ray-worker"} <= set(services)
    for name, svc in services.items():
        build = svc["build"]
        context = (DOCKER / build["context"]).resolve()
        assert context == ROOT and (context / build["dockerfile"]).is_file(), name
        assert svc["image"] == "mas:latest"
    head = services["ray-head"]["command"]
    assert "mas train" in head and "--address" in head
    assert check_command(head) == 2  # ray start --head, mas train
    assert check_command(services["ray-worker"]["command"]) == 1
    assert services["ray-worker"]["depends_on"] == ["ray-head"]
    assert "ray-head:6379" in services["ray-worker"]["command"]
    for volume in services["ray-head"].get("volumes", []):
        host = volume.split(":", 1)[0]
        assert (DOCKER / host).resolve().parent == ROOT


def test_cluster_launcher_yaml():
    doc = yaml.safe_load((DOCKER / "cluster.yaml").read_text())
    schema_path = Path(__import__("ray.autoscaler", fromlist=["x"]).__file__).with_name("ray-schema.json")
    if schema_path.is_file():
        jsonschema = pytest.importorskip("jsonschema")
        jsonschema.validate(doc, json.loads(schema_path.read_text()))  # Ray's own cluster-config schema
    assert doc["docker"]["image"].endswith("/mas:latest")
    assert doc["head_node_type"] in doc["available_node_types"]
    heads = [check_command(c) for c in doc["head_start_ray_commands"]]
    workers = [check_command(c) for c in doc["worker_start_ray_commands"]]
    assert sum(heads) == 1 and sum(workers) == 1
    for remote, local in doc.get("file_mounts", {}).items():
        assert (ROOT / local).exists(), local
    header = [line[1:].strip() for line in (DOCKER / "cluster.yaml").read_text().splitlines() if line.startswith("#")]
    # the `mas train` of the header comment (the job submitted to the cluster) parses too
    submit = next(line for line in header if "mas train" in line)
    check_mas(shlex.split(submit[submit.index("mas train"):].rstrip("\\ ")))
