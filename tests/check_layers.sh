#!/usr/bin/env bash
# The layer rule on the sources: which layer may include which, and no exceptions/RTTI
# in product code. The build's include roots enforce the same from the other side.
set -u
root=${1:-$(dirname "$0")/..}
cd "$root" || exit 2
fail=0
bad() { echo "layer rule: $*"; fail=1; }
src() { find "$1" -name '*.hpp' -o -name '*.cpp' -o -name '*.h' | grep -v '/CMakeFiles/'; }

for f in $(src common); do
  grep -nE '#include "(estimator|hal|drivers|firmware_like)/' "$f" && bad "$f: common includes only common"
done
for f in $(src estimator); do
  grep -nE '#include "(hal|drivers|firmware_like)/' "$f" && bad "$f: estimator never includes hal/drivers/firmware_like"
  grep -nE '#include <(sys/|linux/|unistd\.h|fcntl\.h|poll\.h|pthread\.h|gpiod\.h|time\.h)' "$f" && bad "$f: estimator has no OS includes"
done
for f in $(src hal); do
  grep -nE '#include "(estimator|drivers|firmware_like)/' "$f" && bad "$f: hal includes only hal and common"
done
for f in $(src drivers); do
  grep -nE '#include "(estimator|firmware_like)/' "$f" && bad "$f: drivers implement hal; they do not include the estimator"
done
for layer in common estimator hal drivers firmware_like tools tests; do
  [ -d "$layer" ] || continue
  for f in $(src "$layer"); do
    grep -nE '#include "\.\./' "$f" && bad "$f: no relative includes that climb out of a layer"
  done
done
# Product code: no exceptions, no RTTI. The one exception boundary around cv::FileStorage
# is listed here by name.
allow='estimator/camera/calibration_yaml.cpp firmware_like/app/config_tree_yaml.cpp'
for layer in common estimator hal drivers firmware_like; do
  for f in $(src "$layer"); do
    case " $allow " in *" $f "*) continue ;; esac
    grep -nE '(^|[^_[:alnum:]])(throw|try|catch)([^_[:alnum:]]|$)|dynamic_cast|typeid' "$f" | grep -vE '^\s*[0-9]+:\s*//' && bad "$f: exceptions/RTTI in product code"
  done
done
[ $fail -eq 0 ] && echo "layer rules: ok"
exit $fail
