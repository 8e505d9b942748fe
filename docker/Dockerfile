# CPU image of mas: the learners, the games, the trainers and Ray, for a head or a worker node.
# Build from the repository root:   docker build -f docker/Dockerfile -t mas:latest .
FROM python:3.11-slim

ENV PIP_NO_CACHE_DIR=1 \
    PYTHONUNBUFFERED=1 \
    RAY_USAGE_STATS_ENABLED=0

# torch first, from the CPU wheel index, so the project's dependency resolution keeps it (no CUDA build)
RUN pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu

WORKDIR /opt/mas
COPY pyproject.toml README.md ./
COPY mas ./mas
COPY envs ./envs
COPY trainers ./trainers
RUN pip install .

# configs, benchmarks and studies are read from the working directory (mas train configs/..., mas bench, mas study)
COPY configs ./configs
COPY benchmarks ./benchmarks
COPY studies ./studies

# the Ray ports a head exposes (GCS, dashboard, client, job API through the dashboard)
EXPOSE 6379 8265 10001
CMD ["mas", "--help"]
