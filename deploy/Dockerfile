# Haze in a container: a build stage with the packages of scripts/bootstrap and a slim runtime
# with the programs (haze-inspect, the child that reads uploads, beside haze-server), Mesa's
# llvmpipe (EGL surfaceless) and, under the NVIDIA container toolkit, the GPU through EGL's
# device platform. Configuration only through HAZE_* variables.
#   podman build -f deploy/Dockerfile -t haze .        (or docker build; see docs/DEPLOY.md)
#   --build-arg RUN_TESTS=1 also runs the test suite in the build stage.
FROM debian:bookworm-slim AS build
ARG RUN_TESTS=0
COPY scripts/bootstrap /src/scripts/bootstrap
RUN /src/scripts/bootstrap build && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
RUN cmake --preset release \
 && cmake --build --preset release --target haze-server haze-inspect haze haze-render \
 && if [ "$RUN_TESTS" = 1 ]; then cmake --build --preset release && ctest --test-dir build -E 'scale_out|k8s' --output-on-failure; fi

FROM debian:bookworm-slim
# No manuals, documentation or translations in the runtime (copyright files stay).
RUN printf '%s\n' 'path-exclude /usr/share/doc/*' 'path-include /usr/share/doc/*/copyright' \
      'path-exclude /usr/share/man/*' 'path-exclude /usr/share/info/*' 'path-exclude /usr/share/locale/*' \
      > /etc/dpkg/dpkg.cfg.d/01-haze-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libopenvdb10.0 libopenexr-3-1-30 libpng16-16 libcpp-httplib0.11 libssl3 \
      libegl1 libopengl0 libglvnd0 libegl-mesa0 libgl1-mesa-dri curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /var/lib/haze --shell /usr/sbin/nologin haze \
 && mkdir -p /var/lib/haze && chown haze:haze /var/lib/haze
COPY --from=build /src/build/bin/haze-server /src/build/bin/haze-inspect /src/build/bin/haze /src/build/bin/haze-render /usr/local/bin/
ENV HAZE_HOST=0.0.0.0 \
    HAZE_PORT=8080 \
    HAZE_DATA_DIR=/var/lib/haze \
    NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility
USER haze
VOLUME /var/lib/haze
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD curl -fsS "http://127.0.0.1:${HAZE_PORT}/healthz" || exit 1
ENTRYPOINT ["/usr/local/bin/haze-server"]
