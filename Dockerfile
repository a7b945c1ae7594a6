# One image for every deixis service; compose picks the service by its command.
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 MUJOCO_GL=egl
# Mesa's EGL for MuJoCo's offscreen rendering on the CPU
RUN apt-get update \
 && apt-get install -y --no-install-recommends libegl1 libgl1 libgles2 libglib2.0-0 \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
# torch first, the CPU build, so the project's `torch==2.13.0` pin is already satisfied
RUN pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
COPY pyproject.toml README.md ./
COPY proto proto
COPY runtime runtime
COPY services services
COPY experiment experiment
RUN pip install . && rerun analytics disable

# the web viewer (9090) and Rerun's gRPC (9876); the router listens on 7447
EXPOSE 7447 9090 9876
ENTRYPOINT ["deixis"]
CMD ["up"]
