#!/usr/bin/env bash
# Installs the Debian packages that mract's test suites and targets need, only the missing ones,
# so `make test` works on a fresh machine. Runs apt-get as root (or through sudo).
set -euo pipefail
PKGS=(
  iverilog verilator yosys nextpnr-ice40 fpga-icestorm   # HDL simulation, lint, synthesis, ice40 timing
  gcc-arm-none-eabi libnewlib-arm-none-eabi              # STM32F4 firmware
  qemu-system-arm                                        # firmware-in-the-loop (netduinoplus2)
  clang libclang-rt-14-dev                               # libFuzzer and sanitizers
  cmake                                                  # firmware host build
  chromium                                               # report.html browser test (tests/report/test_browser.py)
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
echo "installing Debian packages: ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
