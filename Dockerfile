# Octopus with EnergyPlus 25.2 and libtorch, for runs and training in containers:
#   docker build --network host -t octopus .
#   docker run --rm octopus run --period 1/9-1/10 --json
#   docker run --rm -v "$PWD/runs:/octopus/runs" octopus train --agent bdq --episodes 30 --out runs/bdq
# Where the public image registry is out of reach, scripts/docker-base.sh
# makes the two bases from Debian's packages (BUILDER and RUNTIME below);
# scripts/docker-check.sh builds and runs it all. `--network host` lets the
# build reach crates.io and PyPI where the bridge network cannot.
ARG BUILDER=rust:1-bookworm
ARG RUNTIME=debian:bookworm-slim

# The build: the venv's EnergyPlus and libtorch (scripts/setup.sh, in its
# image mode), then the two binaries.
FROM ${BUILDER} AS build
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3 python3-venv python3-pip ca-certificates \
 && rm -rf /var/lib/apt/lists/*
# pip reads the system's certificates, as cargo does (an intercepting proxy's
# CA among them where a machine has one).
ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt
WORKDIR /octopus
COPY scripts/setup.sh scripts/
RUN OCTOPUS_SETUP=image scripts/setup.sh
COPY . .
RUN cargo build --release --locked -p octopus -p octopus-agents -p octopus-cosim \
 && scripts/docker-stage.sh /stage

# The runtime: the binaries, EnergyPlus, libtorch's libraries, the models
# and the weather; Python with lxml only for the variables.cfg check.
FROM ${RUNTIME}
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3-lxml libx11-6 libgomp1 \
 && rm -rf /var/lib/apt/lists/* /usr/share/doc/* /usr/share/man/*
COPY --from=build /stage/ /
RUN useradd --uid 1000 --user-group --home-dir /octopus --no-create-home octopus \
 && chown octopus:octopus /octopus/runs
ENV OCTOPUS_HOME=/octopus \
    ENERGYPLUS=/opt/energyplus/energyplus \
    OCTOPUS_PYTHON=/usr/bin/python3 \
    LD_LIBRARY_PATH=/opt/libtorch/lib \
    PATH=/octopus/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
USER octopus
WORKDIR /octopus
VOLUME /octopus/runs
ENTRYPOINT ["/octopus/bin/octopus-container"]
CMD ["run"]
