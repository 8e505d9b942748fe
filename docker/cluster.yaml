# Ray cluster launcher config for mas (AWS example; any provider works the same way):
#   ray up docker/cluster.yaml
#   ray submit docker/cluster.yaml ... or: ray job submit --address http://<head>:8265 --working-dir . -- \
#       mas train configs/pass3on1_multi_schedule.yaml --address auto --workers 64
#   ray down docker/cluster.yaml
# Every node runs the image built from docker/Dockerfile (push it to a registry your nodes can pull).
cluster_name: mas

max_workers: 16
upscaling_speed: 1.0
idle_timeout_minutes: 10

docker:
  image: ghcr.io/YOUR_ORG/mas:latest   # docker build -f docker/Dockerfile -t ghcr.io/YOUR_ORG/mas:latest .
  container_name: mas
  pull_before_run: true
  run_options:
    - --ulimit nofile=65536:65536
    - --shm-size=4g

provider:
  type: aws
  region: us-west-2
  cache_stopped_nodes: false

auth:
  ssh_user: ubuntu

available_node_types:
  head:
    resources: {CPU: 0}          # the head hosts the learner (driver) only
    node_config:
      InstanceType: m5.xlarge
  worker:
    min_workers: 2
    max_workers: 16
    resources: {}
    node_config:
      InstanceType: c5.4xlarge   # 16 vCPUs: 16 rollout workers per node

head_node_type: head

file_mounts:
  /opt/mas/configs: ./configs    # local config edits reach the cluster without rebuilding the image

setup_commands: []

head_start_ray_commands:
  - ray stop
  - ulimit -n 65536; ray start --head --port=6379 --object-manager-port=8076 --dashboard-host=0.0.0.0 --autoscaling-config=~/ray_bootstrap_config.yaml

worker_start_ray_commands:
  - ray stop
  - ulimit -n 65536; ray start --address=$RAY_HEAD_IP:6379 --object-manager-port=8076
