# Users' CI: build the image from the pinned package list and run the tests inside it.
name: ci
on: [push, pull_request]
jobs:
  test:
    runs-on: ubuntu-latest
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - name: Build the image (Debian 13, scripts/debian-packages.txt)
        run: docker build -t fenics-kl .
      - name: Tests (serial, then MPI under mpirun -n 2)
        run: docker run --rm fenics-kl scripts/debian-run pytest
      - name: Main job
        run: docker run --rm fenics-kl fenics-kl run
      - name: Compat tests on the second toolchain (Debian unstable, dolfinx 0.11)
        run: sudo env FENICS_KL_DEBIAN=sid scripts/debian-run pytest -m compat
