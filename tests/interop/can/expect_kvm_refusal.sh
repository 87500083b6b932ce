#!/bin/sh
# expect_kvm_refusal.sh PROBE DEVICE PATTERN: liod_kvm_probe on DEVICE must exit 1 ("unusable")
# with PATTERN in its reason.
out=$("$1" "$2")
rc=$?
echo "$out"
if [ "$rc" != 1 ]; then
  echo "expected exit status 1 from the probe on $2, got $rc"
  exit 1
fi
echo "$out" | grep -q "$3" || { echo "expected '$3' in the probe's reason"; exit 1; }
