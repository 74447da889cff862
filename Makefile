# polydem: the two commands. Each does all set-up on a fresh Debian 12 machine.
#   make run    install packages, build Kokkos and polydem, run the bundled demo and plot it
#   make test   install packages, build Kokkos and polydem, run the whole test suite
#   make cuda   compile for CUDA (sm_90) in build-cuda/ (compile check; no GPU needed): library,
#               executable, perf benchmarks and test_integrator (CUDA_ALL_TESTS=ON: every test)
BUILD      ?= build
CUDA_BUILD ?= build-cuda
JOBS       ?= $(shell nproc)
DEMO       ?= inputs/demo.toml
CMAKE_ARGS ?=

.PHONY: run test build cuda packages clean

packages:
	@bash scripts/install_packages.sh

build: packages
	@cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS) > /dev/null
	@cmake --build $(BUILD) -j $(JOBS)

# Debian's python3 (with python3-matplotlib/-h5py), not whatever python3 comes first on PATH.
PYTHON     ?= /usr/bin/python3

# The demo's 1000 spheres run fastest on one thread: a step is ~10 short kernels, and OpenMP's
# fork-join costs more than their work (2026-12-13, this 2-core VM, 22,000 demo steps: 2.4 s on
# 1 thread, 43 s on 2 while another job ran; OpenMP threads spin-wait for a core). Larger decks:
# `make run RUN_THREADS=2`, or `--threads N` / mpirun ranks by hand.
RUN_THREADS ?= 1
run: build
	$(BUILD)/polydem $(DEMO) --threads $(RUN_THREADS) --overwrite
	$(PYTHON) scripts/plot.py out/demo

test: build
	cd $(BUILD) && OMP_PROC_BIND=false ctest --output-on-failure -j 2

# The CUDA compile check builds the library, the executable, the perf benchmarks and one test
# executable, test_integrator: the only test source with device code (a KOKKOS_LAMBDA); the other
# test sources are host code over the library's headers, which the library and perf already put
# through nvcc. Measured, CPU seconds of a fresh `make cuda` on the 2-core dev VM (at 289aac0):
# library + executable 258, perf 15, the 16 test executables 326 (129 of them test_main.cpp,
# compiled into each; now once), Kokkos, configure and links about 100: the tests were 54 % of
# polydem's own compile. This target now takes 381 CPU-s instead of 699 (wall 337 s instead of
# 891 s, both under load from a concurrent build). CUDA_ALL_TESTS=ON compiles every test.
CUDA_ALL_TESTS ?= OFF
cuda: packages
	@cmake -S . -B $(CUDA_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DPOLYDEM_BACKEND=cuda \
	       -DPOLYDEM_KOKKOS_PREFIX=$(abspath $(CUDA_BUILD))/_kokkos/install \
	       -DPOLYDEM_TESTS_IN_ALL=$(CUDA_ALL_TESTS) $(CMAKE_ARGS) > /dev/null
	@cmake --build $(CUDA_BUILD) -j $(JOBS) --target all test_integrator

clean:
	rm -rf $(BUILD) $(CUDA_BUILD)
