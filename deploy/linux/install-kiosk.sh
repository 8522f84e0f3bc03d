#!/usr/bin/env bash
# Start the Robopatient kiosk at login and restart it after a crash (Linux, current user):
#
#   deploy/linux/install-kiosk.sh [--bundle DIR] [--config FILE] [--no-systemctl]
#   deploy/linux/install-kiosk.sh --remove
#
# Installs ~/.config/systemd/user/robopatient-kiosk.service (Restart=always except the operator's
# maintenance stop, exit 3; log in the user
# journal: `journalctl --user -u robopatient-kiosk -f`) and ~/.config/autostart/robopatient-kiosk.desktop
# (starts the unit at login, with the desktop's DISPLAY/WAYLAND_DISPLAY). Run from the unpacked bundle
# (its deploy/linux/ folder), or give --bundle. --config defaults to the bundle's robopatient.toml.
# --no-systemctl only writes the files (the unit then starts at the next login).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BUNDLE=$(cd "$here/../.." && pwd)  # inside a bundle: <bundle>/deploy/linux
CONFIG=""
SYSTEMCTL=1
REMOVE=0
while [ $# -gt 0 ]; do
  case "$1" in
    --bundle) BUNDLE=$(cd "$2" && pwd); shift ;;
    --config) CONFIG=$(cd "$(dirname "$2")" && pwd)/$(basename "$2"); shift ;;
    --no-systemctl) SYSTEMCTL=0 ;;
    --remove) REMOVE=1 ;;
    *) echo "usage: $0 [--bundle DIR] [--config FILE] [--no-systemctl] | --remove" >&2; exit 2 ;;
  esac
  shift
done

conf=${XDG_CONFIG_HOME:-$HOME/.config}
unit=$conf/systemd/user/robopatient-kiosk.service
entry=$conf/autostart/robopatient-kiosk.desktop

if [ "$REMOVE" = 1 ]; then
  if [ "$SYSTEMCTL" = 1 ]; then
    systemctl --user disable --now robopatient-kiosk.service 2>/dev/null || true
  fi
  rm -f "$unit" "$entry"
  echo "removed $unit and $entry"
  exit 0
fi

if [ ! -x "$BUNDLE/robopatient" ]; then
  echo "install-kiosk: no robopatient executable in $BUNDLE; give --bundle DIR (the unpacked bundle)" >&2
  exit 1
fi
CONFIG=${CONFIG:-$BUNDLE/robopatient.toml}
if [ ! -f "$CONFIG" ]; then
  echo "install-kiosk: config file $CONFIG not found" >&2
  exit 1
fi
case "$BUNDLE$CONFIG" in
  *'%'*|*'|'*|*'"'*) echo "install-kiosk: paths with %, | or \" are not supported: $BUNDLE, $CONFIG" >&2; exit 1 ;;
esac

mkdir -p "$(dirname "$unit")" "$(dirname "$entry")"
sed -e "s|@BUNDLE@|$BUNDLE|g" -e "s|@CONFIG@|$CONFIG|g" "$here/robopatient-kiosk.service" > "$unit"
cp "$here/robopatient-kiosk.desktop" "$entry"
echo "installed $unit"
echo "installed $entry"

if [ "$SYSTEMCTL" = 1 ] && systemctl --user daemon-reload 2>/dev/null; then
  systemctl --user enable robopatient-kiosk.service
  echo "enabled; start now with: systemctl --user start robopatient-kiosk"
else
  echo "the systemd user manager is not reachable here: the kiosk starts at the next desktop login"
fi
echo "log: journalctl --user -u robopatient-kiosk -f"
