# The README's two commands: `make demo` and `make test`. Both run `make build` first.
# WS picks the catkin workspace (default build/ws, git-ignored).
WS ?= $(CURDIR)/build/ws

.PHONY: deps build demo test clean

deps:
	@tools/install_deps.sh

build: deps
	@tools/build_ws.sh "$(WS)"

demo: build
	@tools/run_demo.sh "$(WS)"

test: deps
	@tools/run_tests.sh "$(WS)"

clean:
	rm -rf "$(WS)"
