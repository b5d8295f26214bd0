# Optional benchmark peers, not part of `make test`: `make bench-peers` installs Debian's
# voro++ (pinned: the command, its library and headers) when run as root where apt-get is
# there, and builds .tools/bin/voropp-bench (bench/peers/voropp_bench.cc), which times
# voro++'s library on a site file for `cleave-bench patterns`. Without root or apt it says
# so and only builds the timer if the headers are already installed.

VOROPP_VERSION := 0.5+revert-to-0.4.6+dfsg1-1
VOROPP_PACKAGES := voro++=$(VOROPP_VERSION) voro++-dev=$(VOROPP_VERSION) libvoro++1=$(VOROPP_VERSION)
VOROPP_BENCH := .tools/bin/voropp-bench

.PHONY: bench-peers
bench-peers:
	@if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get install -y --no-install-recommends $(VOROPP_PACKAGES) \
	    || { apt-get update && apt-get install -y --no-install-recommends $(VOROPP_PACKAGES); }; \
	else \
	  echo "bench-peers: installing voro++ $(VOROPP_VERSION) needs root and apt-get; skipped"; \
	fi
	@if [ -f /usr/include/voro++/voro++.hh ]; then \
	  mkdir -p $(dir $(VOROPP_BENCH)) && \
	  c++ -O2 -std=c++17 -o $(VOROPP_BENCH) bench/peers/voropp_bench.cc -lvoro++ && \
	  echo "bench-peers: built $(VOROPP_BENCH)"; \
	else \
	  echo "bench-peers: no voro++ headers (/usr/include/voro++); $(VOROPP_BENCH) not built"; \
	fi
