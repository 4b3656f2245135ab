# The trainer: Python 3.11 with gridsim-client (gridsim-train, gridsim-eval), torch, Ray, and the
# gridsim-server binary (copied from the server image: gridsim-train without --target, and the
# Ray env runners, start their own server). One image for the compose trainers and for the Ray
# head and workers (docker/compose.ray.yaml). Build from the repository root, after the server image:
#   docker build -f docker/Dockerfile -t gridsim-server .
#   docker build -f docker/trainer.Dockerfile -t gridsim-trainer .
# Run as yourself, so that the outputs in the mounted folder are yours (not root's):
#   docker run --rm --user "$(id -u):$(id -g)" -v "$PWD/runs:/runs" --network host gridsim-trainer \
#     --target 127.0.0.1:50051 --episodes 300 --out /runs/ddpg-ieee9
#
# Where the packages come from: PyPI by default. PIP_ARGS adds pip and uv options, e.g. on a machine
# without a registry a wheelhouse made on the host with `pip download` and served over HTTP
# (docker/build.sh does this: --build-arg PIP_ARGS="--no-index --find-links http://127.0.0.1:PORT/"
# with `docker build --network host`). The wheels are not copied into the build context: a COPY
# of them would be a multi-GB layer of its own.
# PyPI's torch is the CUDA build (its nvidia-* wheels make most of the image); where PyTorch's
# CPU wheel index can be reached, --build-arg TORCH_INDEX_URL=<that index> gives a far smaller one.
# On the local base (docker/base/build.sh): --build-arg BASE=gridsim/python:bookworm.
ARG BASE=python:3.11-slim
ARG SERVER_IMAGE=gridsim-server

FROM ${SERVER_IMAGE} AS server

FROM ${BASE}
ARG PIP_ARGS=
ARG TORCH_INDEX_URL=
# uv installs the wheels (in parallel, bytecode compiled on all cores) from its cache: /dev/shm
# with `docker build --shm-size 6g --build-arg UV_CACHE_DIR=/dev/shm/uv` (docker/build.sh) keeps
# the unpacked wheels in memory instead of writing them twice to the image's file system.
ARG UV_CACHE_DIR=/tmp/uv-cache
# triton is torch.compile's GPU compiler: gridsim-client does not use it (1 GB). KEEP_TRITON=1 keeps it.
ARG KEEP_TRITON=0
# Any UID may run it (compose passes the host user's, GRIDSIM_UID:GRIDSIM_GID): a writable HOME and
# matplotlib cache that do not depend on a passwd entry.
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONUNBUFFERED=1 \
    VIRTUAL_ENV=/opt/venv PATH=/opt/venv/bin:$PATH HOME=/tmp MPLCONFIGDIR=/tmp/matplotlib
WORKDIR /runs
ENTRYPOINT ["gridsim-train"]
CMD ["--target", "server:50051", "--wait-for-server", "60", "--episodes", "300", "--out", "/runs/ddpg-ieee9"]
# The one big layer (torch and its CUDA libraries dominate) is the LAST instruction: with the
# classic builder every instruction after it would cost a commit that walks its 5 GB (about a
# minute each on fuse-overlayfs). So everything it needs comes first, and it runs as the image's
# (unprivileged) default user, in folders made for it; the venv is that user's, read-only to others.
RUN chmod 1777 /runs && mkdir -p /opt/venv && chown 1000:1000 /opt/venv
COPY --from=server /usr/local/bin/gridsim-server /usr/local/bin/gridsim /usr/local/bin/
COPY docker/trainer-requirements.txt /opt/gridsim/
COPY client-py/ /opt/gridsim/client-py/
USER 1000:1000
RUN python3 -m venv /opt/venv \
 && pip install -q $PIP_ARGS uv \
 && export UV_CACHE_DIR UV_LINK_MODE=copy UV_COMPILE_BYTECODE=1 \
 && if [ -n "$TORCH_INDEX_URL" ]; then uv pip install --index-url "$TORCH_INDEX_URL" torch; fi \
 && if [ "$KEEP_TRITON" != 1 ]; then echo triton >/tmp/exclude.txt; else : >/tmp/exclude.txt; fi \
 && uv pip install $PIP_ARGS --excludes /tmp/exclude.txt -r /opt/gridsim/trainer-requirements.txt \
 && uv pip install $PIP_ARGS --no-deps /opt/gridsim/client-py \
 && pip uninstall -q -y uv && rm -rf "$UV_CACHE_DIR" /tmp/exclude.txt \
 && gridsim-train --help >/dev/null && python -c "import gridsim_client, ray, torch" \
 && gridsim-server --version && rm -rf /tmp/matplotlib /tmp/.cache
