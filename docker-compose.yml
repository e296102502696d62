# Deployment: Redis (broker + live streams), PostgreSQL (job database), MinIO (job files), the
# API, and workers. Workers share no disk with the API: their results and checkpoints go to MinIO.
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
  # The bucket is created on first use.
  SPH_STORAGE_URL: s3://sph-results
  SPH_S3_ENDPOINT_URL: http://minio:9000
  SPH_S3_ACCESS_KEY: ${MINIO_ROOT_USER:-sph}
  SPH_S3_SECRET_KEY: ${MINIO_ROOT_PASSWORD:-sph-minio-secret}

x-worker: &worker
  build:
    context: .
    dockerfile: docker/Dockerfile
    target: worker
  environment:
    <<: *sph-env
  volumes:
    - kernel-cache:/cache       # /data is scratch: a job's files live in MinIO
  depends_on:
    redis:
      condition: service_healthy
    postgres:
      condition: service_healthy
    minio:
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

  minio:
    image: minio/minio
    command: ["server", "/data", "--console-address", ":9001"]
    environment:
      MINIO_ROOT_USER: ${MINIO_ROOT_USER:-sph}
      MINIO_ROOT_PASSWORD: ${MINIO_ROOT_PASSWORD:-sph-minio-secret}
    volumes:
      - minio-data:/data
    ports:
      - "127.0.0.1:9001:9001"   # the MinIO console, on this host only
    healthcheck:
      test: ["CMD", "mc", "ready", "local"]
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
      - api-cache:/data           # its read-through copy of the job files it serves
    ports:
      - "8000:8000"
    depends_on:
      redis:
        condition: service_healthy
      postgres:
        condition: service_healthy
      minio:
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
  minio-data:
  api-cache:
  kernel-cache:
