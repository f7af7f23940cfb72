# capgrasp offline builder: builds a release file from meshes mounted at /data.
#   docker build -f docker/Dockerfile.builder -t capgrasp-builder .
#   docker run --rm -v $PWD/meshes:/data -v $PWD/out:/out capgrasp-builder \
#     --input /data --out /out/release.db
FROM debian:12
COPY docker/debian-packages.txt /tmp/debian-packages.txt
RUN apt-get update \
 && grep -vE '^\s*(#|$)' /tmp/debian-packages.txt | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
COPY . /src
RUN cmake -S /src -B /build -DCMAKE_BUILD_TYPE=Release -DCAPGRASP_BUILD_TESTS=OFF -DCAPGRASP_BUILD_BENCH=OFF \
 && cmake --build /build -j"$(nproc)" \
 && install /build/builder/capgrasp-build /build/tools/capgrasp-* /usr/local/bin/
ENTRYPOINT ["capgrasp-build"]
