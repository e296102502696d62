"""The deployment files: the compose file is valid Compose, and it configures what exists.

Validated twice: by ``docker-compose config`` (Debian's docker-compose, installed by
``.ci/run``) and against the Compose Specification JSON schema that package ships. Then the
contracts a schema cannot see: every ``SPH_*`` variable is a real setting, every build target
exists in the Dockerfile, the GPU worker reserves an NVIDIA device, and the workers keep job
files in MinIO, not on a volume shared with the API.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import jsonschema
import pytest
import yaml

from server.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "docker-compose.yml"
SPEC = Path("/usr/lib/python3/dist-packages/compose/config/compose_spec.json")


def _compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text())


def test_docker_compose_config_accepts_the_file():
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.fail("docker-compose is not installed (.ci/run installs Debian's package)")
    r = subprocess.run([exe, "-f", str(COMPOSE), "config", "-q"], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr


def test_the_file_matches_the_compose_specification_schema():
    if not SPEC.exists():
        pytest.fail(f"{SPEC} missing (Debian's docker-compose package ships it)")
    import json
    # It names a 2019-09 URL jsonschema does not recognise; its keywords are draft 7's.
    jsonschema.Draft7Validator(json.loads(SPEC.read_text())).validate(_compose())


def test_every_sph_variable_is_a_setting_and_production_settings_load():
    env = _compose()["x-sph-env"]
    fields = {f"SPH_{name.upper()}" for name in Settings.model_fields}
    unknown = {k for k in env if k.startswith("SPH_")} - fields
    assert not unknown, f"compose sets variables no setting reads: {unknown}"
    values = {k.removeprefix("SPH_").lower(): re.sub(r"\$\{(\w+):-([^}]*)\}", r"\2", str(v))
              for k, v in env.items()}
    s = Settings(**values)
    assert s.environment == "production" and s.db_url.startswith("postgresql")


def test_services_build_existing_targets_and_the_gpu_worker_reserves_a_gpu():
    services = _compose()["services"]
    assert {"redis", "postgres", "api", "worker-gpu"} <= set(services)
    dockerfile = (ROOT / "docker" / "Dockerfile").read_text()
    targets = set(re.findall(r"^FROM \S+ AS (\w+)", dockerfile, re.M))
    for name, svc in services.items():
        if "build" in svc:
            assert svc["build"]["target"] in targets, name
    devices = services["worker-gpu"]["deploy"]["resources"]["reservations"]["devices"]
    assert devices[0]["driver"] == "nvidia" and "gpu" in devices[0]["capabilities"]
    assert "-Q" in services["worker-gpu"]["command"] and "gpu" in services["worker-gpu"]["command"]


def test_workers_share_no_disk_with_the_api_and_store_files_in_minio():
    compose = _compose()
    services, env = compose["services"], compose["x-sph-env"]
    for name in ("worker-gpu", "worker-cpu"):
        assert services[name]["volumes"] == ["kernel-cache:/cache"], name
        assert services[name]["depends_on"]["minio"]["condition"] == "service_healthy", name
    assert env["SPH_STORAGE_URL"].startswith("s3://")
    assert env["SPH_S3_ENDPOINT_URL"] == "http://minio:9000"
    assert services["minio"]["command"][:2] == ["server", "/data"]
    assert "healthcheck" in services["minio"]
