#!/usr/bin/env bash
# Peers of the sparse-factorisation and FE-road benchmarks (benches/bench_factor.py,
# benches/bench_fe_peers.py): CHOLMOD via scikit-sparse, and OpenSeesPy.
# scikit-sparse 0.4.16 builds against Debian's libsuitesparse-dev (SuiteSparse 5.12); newer releases
# need SuiteSparse 7 and do not build against it. Installs into the Python environment of `python3`
# (activate your virtualenv first). Needs root for apt-get.
set -euo pipefail
PY=${PYTHON:-python3}
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update
# libopenblas0-pthread switches Debian's libblas.so.3 / liblapack.so.3 alternatives to OpenBLAS:
# without it CHOLMOD runs on the reference (netlib) BLAS, many times slower, an unfair peer.
$SUDO apt-get install -y --no-install-recommends libsuitesparse-dev libopenblas0-pthread
# The sdist's build needs Cython < 3 and numpy at build time; build without isolation against them.
"$PY" -m pip install "cython<3" setuptools wheel numpy
"$PY" -m pip install --no-build-isolation "scikit-sparse==0.4.16"
"$PY" -c "import sksparse.cholmod as c; print('scikit-sparse OK, CHOLMOD', c.__name__)"
# OpenSeesPy (a wheel with its own solvers): the FE-road pass peer (fe_pass_vs_opensees).
"$PY" -m pip install "openseespy>=3.7"
"$PY" -c "import openseespy.opensees as ops; ops.wipe(); print('OpenSeesPy OK')"
