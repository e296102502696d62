# Deployment: Redis (broker + live streams), PostgreSQL (job database), the API, and workers.
#   docker compose -p sph up -d --scale worker-gpu=2     # one GPU worker per GPU
# Settings are SPH_* environment variables (README: Service configuration).

x-sph-env: &sph-env
  SPH_ENVIRONMENT: production
  SPH_DATA_DIR: /data
  SPH_DATABASE_URL: postgresql+psycopg://sph:${POSTGRES_PASSWORD:-sph}@postgres:5432/sph
  SPH_BROKER_URL: redis://redis:6379/0
  SPH_REDIS_URL: redis://redis:6379/1
  SPH_MAX_PARTICLES: ${SPH_MAX_PARTICLES:-20000000}
  SPH_MAX_ACTIVE_JOBS_PER_USER: ${SPH_MAX_ACTIVE_JOBS_PER_USER:-4}

x-worker: &worker
  build:
    context: .
    dockerfile: docker/Dockerfile
    target: worker
  environment:
    <<: *sph-env
  volumes:
    - jobs-data:/data
    - kernel-cache:/cache
  depends_on:
    redis:
      condition: service_healthy
    postgres:
      condition: service_healthy
  restart: unless-stopped

services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  postgres:
    image: postgres:16-alpine
    environment:
      POSTGRES_USER: sph
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-sph}
      POSTGRES_DB: sph
    volumes:
      - pg-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U sph -d sph"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  api:
    build:
      context: .
      dockerfile: docker/Dockerfile
      target: api
    environment:
      <<: *sph-env
    volumes:
      - jobs-data:/data
    ports:
      - "8000:8000"
    depends_on:
      redis:
        condition: service_healthy
      postgres:
        condition: service_healthy
    restart: unless-stopped

  worker-gpu:
    <<: *worker
    environment:
      <<: *sph-env
      # Each replica reserves one GPU and sees it as device 0.
      CUDA_VISIBLE_DEVICES: "0"
    command: ["celery", "-A", "worker.app", "worker", "-Q", "gpu", "--pool", "solo",
              "-n", "gpu@%h", "--without-gossip", "--without-mingle"]
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]

  worker-cpu:
    <<: *worker
    command: ["celery", "-A", "worker.app", "worker", "-Q", "cpu", "--pool", "solo",
              "-n", "cpu@%h", "--without-gossip", "--without-mingle"]

volumes:
  redis-data:
  pg-data:
  jobs-data:
  kernel-cache:
