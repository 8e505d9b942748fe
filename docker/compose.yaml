# A Ray head and N workers from the mas image; the head trains through --address.
#   docker compose -f docker/compose.yaml up --build --scale ray-worker=4
# Runs land in ./runs (mounted at /opt/mas/runs). MAS_WORKERS must not exceed the workers' CPUs in total
# (each worker node offers MAS_WORKER_CPUS Ray CPUs; the head offers none: it only runs the learner).
# Ray's token authentication is disabled on this private compose network (RAY_AUTH_MODE); on a shared
# network keep it on and mount the same token (~/.ray/auth_token) into every container instead.
name: mas

x-mas: &mas
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: mas:latest
  environment:
    RAY_AUTH_MODE: disabled
    RAY_USAGE_STATS_ENABLED: "0"
  shm_size: 2gb

services:
  ray-head:
    <<: *mas
    hostname: ray-head
    ports:
      - "8265:8265"   # dashboard and job submission API: ray job submit --address http://localhost:8265
    volumes:
      - ../runs:/opt/mas/runs
    command: >-
      bash -c "ray start --head --port=6379 --num-cpus=0 --dashboard-host=0.0.0.0 &&
      mas train configs/pass3on1_multi_schedule.yaml --address auto --workers ${MAS_WORKERS:-4}
      --checkpoint-every 100 --run-dir runs/compose-fig7 &&
      ray stop"

  ray-worker:
    <<: *mas
    depends_on:
      - ray-head
    deploy:
      replicas: 4
    command: ray start --address=ray-head:6379 --num-cpus=${MAS_WORKER_CPUS:-1} --block
