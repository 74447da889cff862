# polydem: the two commands. Each does all set-up on a fresh Debian 12 machine.
#   make run    install packages, build Kokkos and polydem, run the bundled demo and plot it
#   make test   install packages, build Kokkos and polydem, run the whole test suite
#   make cuda   compile everything for CUDA (sm_90) in build-cuda/ (compile check; no GPU needed)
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

run: build
	$(BUILD)/polydem $(DEMO)
	$(PYTHON) scripts/plot.py out/demo

test: build
	cd $(BUILD) && OMP_PROC_BIND=false ctest --output-on-failure -j 2

cuda: packages
	@cmake -S . -B $(CUDA_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DPOLYDEM_BACKEND=cuda \
	       -DPOLYDEM_KOKKOS_PREFIX=$(abspath $(CUDA_BUILD))/_kokkos/install $(CMAKE_ARGS) > /dev/null
	@cmake --build $(CUDA_BUILD) -j $(JOBS)

clean:
	rm -rf $(BUILD) $(CUDA_BUILD)
