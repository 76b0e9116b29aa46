# The TeleGait service image (API and workers; docker-compose.yml runs both from it).
# Stage 1 builds the dashboard; stage 2 installs the backend with its server extra and serves it.
FROM node:20-bookworm-slim AS dashboard
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY frontend/ ./
COPY backend/telegait/gait/data /src/backend/telegait/gait/data
RUN npm run build

FROM python:3.11-slim-bookworm
WORKDIR /app
COPY backend backend
COPY migrations migrations
RUN pip install --no-cache-dir "./backend[server]"
COPY --from=dashboard /src/frontend/dist /app/frontend/dist
ENV TELEGAIT_SERVER__DASHBOARD_DIR=/app/frontend/dist
EXPOSE 8000
CMD ["telegait", "serve", "--host", "0.0.0.0", "--workers", "0"]
