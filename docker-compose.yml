# One training service per experiment configuration: the paper's sweeps (the
# five reward-weight rows and the four-step subsystem ablation), the main
# table's agents, the paper's own settings, the steps of the settings table
# between the paper's and ours, and the variants tried after ours. Each
# writes its own run folder under ./runs/sweep on the host, as the image's
# user (uid 1000: `chown 1000 runs/sweep`, or set OCTOPUS_USER=UID:GID):
#   docker-compose build                  # the image (OCTOPUS_BUILDER and
#                                         # OCTOPUS_RUNTIME: the bases, see
#                                         # scripts/docker-base.sh)
#   docker-compose up rho-2-3-1-1         # one service
#   EPISODES=200 docker-compose up        # every service, a smaller budget
# A service stopped and started again continues from its last checkpoint
# (the image's entrypoint turns `--out DIR` into `--resume DIR` once DIR has
# one). The same file deploys on a Docker Swarm with docker-stack.yml (see
# there). `docker compose` (the plugin) reads it as Debian's docker-compose
# does. The image's entrypoint runs octopus, so each `command` is octopus's
# arguments.

x-octopus: &octopus
  build:
    context: .
    network: host
    args:
      BUILDER: ${OCTOPUS_BUILDER:-rust:1-bookworm}
      RUNTIME: ${OCTOPUS_RUNTIME:-debian:bookworm-slim}
  image: octopus
  # A signal-forwarding init as PID 1, so that `docker-compose stop` ends a
  # training run at once instead of after the stop timeout.
  init: true
  user: ${OCTOPUS_USER:-1000:1000}
  volumes:
    - ./runs:/octopus/runs

services:
  rho-1-1-1-1:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/rho-1-1-1-1.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/rho-1-1-1-1", "--quiet"]
  rho-5-1-1-1:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/rho-5-1-1-1.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/rho-5-1-1-1", "--quiet"]
  rho-10-1-1-1:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/rho-10-1-1-1.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/rho-10-1-1-1", "--quiet"]
  rho-2-3-1-1:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/rho-2-3-1-1.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/rho-2-3-1-1", "--quiet"]
  rho-2-5-1-1:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/rho-2-5-1-1.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/rho-2-5-1-1", "--quiet"]
  ablation-h:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/ablation-h.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/ablation-h", "--quiet"]
  ablation-hl:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/ablation-hl.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/ablation-hl", "--quiet"]
  ablation-hlb:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/ablation-hlb.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/ablation-hlb", "--quiet"]
  ablation-hlbw:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/ablation-hlbw.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/ablation-hlbw", "--quiet"]
  # The main table's agents (one BDQ and one DDQN-HVAC per city) and the
  # paper's own settings, for the table of what helped.
  ours-chicago-bdq:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/main/ours-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/chicago-bdq", "--quiet"]
  ours-chicago-ddqn-hvac:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/main/ddqn-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/chicago-ddqn-hvac", "--quiet"]
  ours-merced-bdq:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/main/ours-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/merced-bdq", "--quiet"]
  ours-merced-ddqn-hvac:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/main/ddqn-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/merced-ddqn-hvac", "--quiet"]
  paper-chicago:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/sweeps/paper-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/paper-chicago", "--quiet"]
  # DDQN-HVAC's equal tuning: BDQ's PMV penalty (1.5) in each city, and
  # the end of ε that BDQ's search tried (0.0127) in Chicago (in Merced it
  # won, and is the main file's; its 0.05 before is a tried one below).
  tuning-ddqn-pmv-penalty-1.5-chicago:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/tuning/ddqn-pmv-penalty-1.5-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/tuning-ddqn-pmv-penalty-1.5-chicago", "--quiet"]
  tuning-ddqn-pmv-penalty-1.5-merced:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/tuning/ddqn-pmv-penalty-1.5-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/tuning-ddqn-pmv-penalty-1.5-merced", "--quiet"]
  tuning-ddqn-epsilon-end-0.0127-chicago:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/tuning/ddqn-epsilon-end-0.0127-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/tuning-ddqn-epsilon-end-0.0127-chicago", "--quiet"]
  before-epsilon-end-merced-ddqn-hvac:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/tried/ddqn-before-epsilon-end-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/before-epsilon-end-merced-ddqn-hvac", "--quiet"]
  settings-penalty-annealed-gaussian:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-penalty-annealed-gaussian.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-penalty-annealed-gaussian", "--quiet"]
  settings-ours-epsilon-each-branch:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-ours-epsilon-each-branch.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-ours-epsilon-each-branch", "--quiet"]
  settings-one-rate-per-step:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-one-rate-per-step.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-one-rate-per-step", "--quiet"]
  settings-epsilon-scale-tenth:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-epsilon-scale-tenth.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-epsilon-scale-tenth", "--quiet"]
  settings-outdoor-minus-indoor:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-outdoor-minus-indoor.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-outdoor-minus-indoor", "--quiet"]
  settings-own-setpoint-trunk:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-own-setpoint-trunk.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-own-setpoint-trunk", "--quiet"]
  settings-window-unlocked:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-window-unlocked.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-window-unlocked", "--quiet"]
  settings-lockout-only:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-lockout-only.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-lockout-only", "--quiet"]
  settings-interlock:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-interlock.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-interlock", "--quiet"]
  settings-independent-targets:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-independent-targets.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-independent-targets", "--quiet"]
  settings-heating-season-merced:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-heating-season-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-heating-season-merced", "--quiet"]
  settings-window-contact-merced:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-window-contact-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-window-contact-merced", "--quiet"]
  settings-window-contact-chicago:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-window-contact-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-window-contact-chicago", "--quiet"]
  settings-pmv-penalty-0.75-chicago:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-pmv-penalty-0.75-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-pmv-penalty-0.75-chicago", "--quiet"]
  settings-wider-network-chicago:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-wider-network-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-wider-network-chicago", "--quiet"]
  before-heating-setback-chicago-bdq:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-before-heating-setback-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/before-heating-setback-chicago-bdq", "--quiet"]
  before-heating-setback-chicago-ddqn-hvac:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/tried/ddqn-before-heating-setback-chicago.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/before-heating-setback-chicago-ddqn-hvac", "--quiet"]
  before-heating-setback-merced-bdq:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-before-heating-setback-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/before-heating-setback-merced-bdq", "--quiet"]
  before-heating-setback-merced-ddqn-hvac:
    <<: *octopus
    command: ["train", "--agent", "ddqn-hvac", "--config", "energyplus_models/octopus_office/experiments/tried/ddqn-before-heating-setback-merced.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/before-heating-setback-merced-ddqn-hvac", "--quiet"]
  settings-warm-start:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-warm-start.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-warm-start", "--quiet"]
  settings-warm-start-frozen:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-warm-start-frozen.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-warm-start-frozen", "--quiet"]
  settings-penalty-epsilon-per-branch:
    <<: *octopus
    command: ["train", "--agent", "bdq", "--config", "energyplus_models/octopus_office/experiments/tried/settings-penalty-epsilon-per-branch.toml", "--episodes", "${EPISODES:-1000}", "--out", "runs/sweep/settings-penalty-epsilon-per-branch", "--quiet"]
