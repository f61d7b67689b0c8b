# Docker Swarm: the compose file's services as a stack, one task each,
# restarted when it fails and resumed from its checkpoint, its run folder on
# the stack's `runs` volume:
#   docker stack deploy -c docker-compose.yml -c docker-stack.yml octopus
# A swarm builds nothing: `docker-compose build` (or `docker build`) first,
# and on every node the same image (a registry's, or `docker save octopus |
# ssh HOST docker load`). With several nodes, `runs` must be a volume that
# every node reaches (an NFS volume: driver_opts type, o and device below)
# so that a task restarted elsewhere finds its checkpoint; on one node the
# local volume does. scripts/docker-check.sh deploys two of the services.

x-swarm: &swarm
  volumes:
    - runs:/octopus/runs
  deploy:
    restart_policy:
      condition: on-failure
      delay: 5s

services:
  rho-1-1-1-1: *swarm
  rho-5-1-1-1: *swarm
  rho-10-1-1-1: *swarm
  rho-2-3-1-1: *swarm
  rho-2-5-1-1: *swarm
  ablation-h: *swarm
  ablation-hl: *swarm
  ablation-hlb: *swarm
  ablation-hlbw: *swarm
  ours-chicago-bdq: *swarm
  ours-chicago-ddqn-hvac: *swarm
  ours-merced-bdq: *swarm
  ours-merced-ddqn-hvac: *swarm
  paper-chicago: *swarm
  tuning-ddqn-pmv-penalty-1.5-chicago: *swarm
  tuning-ddqn-pmv-penalty-1.5-merced: *swarm
  tuning-ddqn-epsilon-end-0.0127-chicago: *swarm
  before-epsilon-end-merced-ddqn-hvac: *swarm
  settings-penalty-annealed-gaussian: *swarm
  settings-ours-epsilon-each-branch: *swarm
  settings-one-rate-per-step: *swarm
  settings-epsilon-scale-tenth: *swarm
  settings-outdoor-minus-indoor: *swarm
  settings-own-setpoint-trunk: *swarm
  settings-window-unlocked: *swarm
  settings-lockout-only: *swarm
  settings-interlock: *swarm
  settings-independent-targets: *swarm
  settings-heating-season-merced: *swarm
  settings-window-contact-merced: *swarm
  settings-window-contact-chicago: *swarm
  settings-pmv-penalty-0.75-chicago: *swarm
  settings-wider-network-chicago: *swarm
  before-heating-setback-chicago-bdq: *swarm
  before-heating-setback-chicago-ddqn-hvac: *swarm
  before-heating-setback-merced-bdq: *swarm
  before-heating-setback-merced-ddqn-hvac: *swarm
  settings-warm-start: *swarm
  settings-warm-start-frozen: *swarm
  settings-penalty-epsilon-per-branch: *swarm

volumes:
  runs:
    # driver_opts:
    #   type: nfs
    #   o: addr=NFS-SERVER,rw
    #   device: ":/export/octopus-runs"
