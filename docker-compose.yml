# TeleGait processing service, scale-out configuration (docs/service.md): PostgreSQL, Redis
# (queue), MinIO (S3-compatible blobs), the API and two workers. Same settings as the tests'
# distributed run. Set TELEGAIT_SECRET_KEY before `docker compose up`.
x-telegait: &telegait
  image: telegait:latest
  build:
    context: .
    dockerfile: Dockerfile
  environment:
    TELEGAIT_SERVER__ENVIRONMENT: production
    TELEGAIT_SERVER__SECRET_KEY: ${TELEGAIT_SECRET_KEY:?set TELEGAIT_SECRET_KEY}
    TELEGAIT_SERVER__DATABASE_URL: postgresql+psycopg://telegait:telegait@postgres:5432/telegait
    TELEGAIT_SERVER__QUEUE_URL: redis://redis:6379/0
    TELEGAIT_SERVER__BLOB_URL: s3://telegait/blobs
    TELEGAIT_SERVER__S3_ENDPOINT_URL: http://minio:9000
    TELEGAIT_SERVER__MIGRATIONS_DIR: /app/migrations
    AWS_ACCESS_KEY_ID: telegait
    AWS_SECRET_ACCESS_KEY: telegait-minio-secret
  depends_on:
    postgres: {condition: service_healthy}
    redis: {condition: service_started}
    minio: {condition: service_started}

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: telegait
      POSTGRES_PASSWORD: telegait
      POSTGRES_DB: telegait
    volumes: [pgdata:/var/lib/postgresql/data]
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U telegait"]
      interval: 2s
      retries: 30
  redis:
    image: redis:7
  minio:
    image: minio/minio:latest
    command: server /data
    environment:
      MINIO_ROOT_USER: telegait
      MINIO_ROOT_PASSWORD: telegait-minio-secret
    volumes: [miniodata:/data]
  migrate:
    <<: *telegait
    command: ["python", "-m", "telegait.server.cli", "db", "upgrade"]
    restart: "no"
  api:
    <<: *telegait
    command: ["python", "-m", "telegait.server.cli", "serve", "--host", "0.0.0.0",
              "--workers", "0", "--no-migrate"]
    ports: ["8000:8000"]
  worker-1:
    <<: *telegait
    command: ["python", "-m", "telegait.server.cli", "worker"]
  worker-2:
    <<: *telegait
    command: ["python", "-m", "telegait.server.cli", "worker"]

volumes:
  pgdata:
  miniodata:
