# MPRL Arena batch image: `arena batch CONFIG.toml` in a container, results in /results.
#
#   docker build -t mprl-arena .                      # base python:3.11-slim, project from the package index
#   docker run --rm -v "$PWD/results:/results" mprl-arena              # runs /config/batch.toml
#   docker run --rm -v "$PWD/my.toml:/config/batch.toml:ro" -v "$PWD/results:/results" mprl-arena
#
# Offline build: put the project's wheels in ./wheelhouse (scripts/container-smoke.sh shows how) and pip
# installs from there only (--no-index). BASE may be any image with python3 >= 3.11 and its venv module.
ARG BASE=python:3.11-slim

FROM ${BASE} AS build
# Marks the build stage's image, which a builder may keep as a cache (scripts/container-smoke.sh prunes it).
LABEL org.mprl-arena.stage=build
# The CPU build of torch; without this index pip picks the multi-GB CUDA wheel. Unused with a wheelhouse.
ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1
RUN python3 -m venv /opt/arena
COPY . /src
RUN if ls /src/wheelhouse/*.whl >/dev/null 2>&1; then \
        /opt/arena/bin/pip install --no-index --find-links /src/wheelhouse /src; \
    else \
        /opt/arena/bin/pip install --extra-index-url "${TORCH_INDEX}" -c /src/constraints.txt /src; \
    fi

# The runtime stage gets the virtual environment only: no sources, no wheelhouse, no build tools.
FROM ${BASE}
ARG UID=10001
COPY --from=build /opt/arena /opt/arena
COPY examples/batch.toml /config/batch.toml
RUN useradd --create-home --uid "${UID}" arena && mkdir -p /results && chown arena /results
ENV PATH=/opt/arena/bin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin PYTHONUNBUFFERED=1 MPLCONFIGDIR=/tmp/matplotlib
USER arena
WORKDIR /results
VOLUME ["/results"]
ENTRYPOINT ["arena"]
CMD ["batch", "/config/batch.toml", "--out", "/results"]
