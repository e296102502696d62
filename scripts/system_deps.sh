#!/usr/bin/env bash
# System programs the tests use, from Debian's packages, installed only when missing and without
# recommended packages (no Docker engine, containerd or avahi come with docker-compose):
# redis-server (the broker the service tests start), docker-compose (validates the compose file
# with `docker-compose config`, which needs no Docker engine), chromium (the web page's browser
# tests), PostgreSQL's server programs (the tests start their own cluster in a temporary folder,
# tests/service/harness.py: PostgresCluster; no system cluster or access rule is needed).
set -euo pipefail
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
need=()
command -v redis-server >/dev/null || need+=(redis-server)
command -v docker-compose >/dev/null || need+=(docker-compose)
command -v chromium >/dev/null || need+=(chromium fonts-liberation)   # fonts: a recommends
compgen -G "/usr/lib/postgresql/*/bin/initdb" >/dev/null || need+=(postgresql)
if [ ${#need[@]} -gt 0 ]; then
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${need[@]}"
fi
