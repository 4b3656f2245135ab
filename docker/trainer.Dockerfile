# The trainer: Python 3.11, gridsim-client and torch; runs gridsim-train (or gridsim-eval)
# against a gridsim-server. Build from the repository root:
#   docker build -f docker/trainer.Dockerfile -t gridsim-trainer .
# Run as yourself, so that the outputs in the mounted folder are yours (not root's):
#   docker run --rm --user "$(id -u):$(id -g)" -v "$PWD/runs:/runs" --network host gridsim-trainer \
#     --target 127.0.0.1:50051 --episodes 300 --out /runs/ddpg-ieee9
# PyPI's torch is the CUDA build (several GB with its nvidia-* wheels). For a CPU-only image,
# pass a CPU wheel index, e.g. --build-arg TORCH_INDEX_URL=<PyTorch's CPU wheel index>.
# trainer.Dockerfile.dockerignore limits the context to client-py/ (the root .dockerignore does
# the same for the classic builder). Not built in the development sessions: see docker/README.md.
FROM python:3.11-slim

ARG TORCH_INDEX_URL=
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONUNBUFFERED=1

WORKDIR /opt/gridsim
COPY client-py/ client-py/
RUN if [ -n "$TORCH_INDEX_URL" ]; then pip install --index-url "$TORCH_INDEX_URL" torch; fi \
 && pip install ./client-py \
 && gridsim-train --help >/dev/null \
 && mkdir -p /runs && chmod 1777 /runs

# Any UID may run it (compose passes the host user's, GRIDSIM_UID:GRIDSIM_GID): a writable HOME and
# matplotlib cache that do not depend on a passwd entry. The default user is not root either.
ENV HOME=/tmp MPLCONFIGDIR=/tmp/matplotlib
USER 1000:1000
WORKDIR /runs
ENTRYPOINT ["gridsim-train"]
CMD ["--target", "server:50051", "--wait-for-server", "60", "--episodes", "300", "--out", "/runs/ddpg-ieee9"]
