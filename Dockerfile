# fenics-kl on the pinned Debian 13 toolchain.
#   docker build -t fenics-kl .
#   docker run --rm fenics-kl                      # the test suite (default command)
#   docker run --rm -v "$PWD/out:/out" fenics-kl fenics-kl run scenes/cap-lambda5.toml --out /out
# The package list is scripts/debian-packages.txt, the same file scripts/debian-run
# builds its root filesystem from: the image and the rootfs cannot drift apart.
FROM debian:trixie-slim

ENV DEBIAN_FRONTEND=noninteractive \
    OMPI_ALLOW_RUN_AS_ROOT=1 \
    OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    OMPI_MCA_rmaps_base_oversubscribe=1 \
    PRTE_MCA_rmaps_default_mapping_policy=:oversubscribe \
    OMPI_MCA_mpi_yield_when_idle=1 \
    OMPI_MCA_btl=self,sm \
    MPLBACKEND=Agg

COPY scripts/debian-packages.txt /tmp/debian-packages.txt
RUN apt-get update \
 && sed -e 's/#.*//' -e 's/[[:space:]]//g' /tmp/debian-packages.txt | grep -v '^$' \
    | xargs apt-get install -y --no-install-recommends \
 && apt-get clean && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/fenics-kl
COPY . .
RUN pip install --no-deps --no-build-isolation --break-system-packages . \
 && python3 -c "import fenics_kl, dolfinx; print('fenics-kl', fenics_kl.__version__, 'dolfinx', dolfinx.__version__)"

# Inside the image the host is Debian 13 with the packages: scripts/debian-run runs directly.
CMD ["scripts/debian-run", "pytest"]
