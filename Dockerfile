# Octopus with EnergyPlus 25.2 and libtorch, for training runs in containers:
#   docker build -t octopus .
#   docker run --rm -v "$PWD/runs:/octopus/runs" octopus train --agent bdq --episodes 30 --out runs/bdq
# The image runs the same scripts/setup.sh as a checkout does.
FROM rust:1-bookworm

RUN apt-get update \
 && apt-get install -y --no-install-recommends python3 python3-venv python3-pip procps \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /octopus
COPY . .
RUN scripts/setup.sh && cargo build --release --locked -p octopus -p octopus-agents

ENTRYPOINT ["/octopus/target/release/octopus"]
CMD ["run"]
