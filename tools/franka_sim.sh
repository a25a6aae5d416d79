#!/usr/bin/env bash
# franka-sim, the Franka FCI simulator (MuJoCo inside), for chasles' tests and rehearsals.
#
#   tools/franka_sim.sh install   # its own venv (it pins numpy 1.x), the offline FR3 MJCF
#   tools/franka_sim.sh start     # serve on 127.0.0.1:1337, wait until it answers
#   tools/franka_sim.sh status    # running or not (exit 0 / 1)
#   tools/franka_sim.sh stop      # stop it by its PID
#
# Everything lives in $FRANKA_SIM_HOME (default: .franka-sim/ in the repository):
# venv/, fr3.xml (the model, see tools/franka_sim_mjcf.py), server.pid, server.log.
# Nothing is fetched at run time: FR3_MJCF points franka-sim at fr3.xml.
set -euo pipefail

TOOLS="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
HOME_DIR="${FRANKA_SIM_HOME:-$TOOLS/../.franka-sim}"
mkdir -p "$HOME_DIR"
HOME_DIR="$(cd "$HOME_DIR" && pwd)"
VENV="$HOME_DIR/venv"
MJCF="$HOME_DIR/fr3.xml"
PIDFILE="$HOME_DIR/server.pid"
LOG="$HOME_DIR/server.log"
VERSION="${FRANKA_SIM_VERSION:-1.1.7}"
PYTHON="${PYTHON:-python3}"
HOST=127.0.0.1
PORT=1337

running() {
  [[ -f "$PIDFILE" ]] && kill -0 "$(cat "$PIDFILE")" 2>/dev/null
}

install() {
  if [[ ! -x "$VENV/bin/python" ]]; then
    "$PYTHON" -m venv "$VENV"
  fi
  "$VENV/bin/pip" install -q "franka-sim==$VERSION"
  "$VENV/bin/python" "$TOOLS/franka_sim_mjcf.py" "$MJCF" >/dev/null
  echo "franka-sim $VERSION installed in $VENV; model $MJCF"
}

start() {
  if running; then
    echo "franka-sim already running (pid $(cat "$PIDFILE"))"
    return 0
  fi
  [[ -x "$VENV/bin/python" && -f "$MJCF" ]] || { echo "franka-sim is not installed: run $0 install" >&2; return 1; }
  FR3_MJCF="$MJCF" nohup "$VENV/bin/python" "$TOOLS/franka_sim_server.py" >"$LOG" 2>&1 &
  echo $! >"$PIDFILE"
  # Ready = the real FCI handshake and one streamed state (franka-sim-check), not an open port.
  for _ in $(seq 1 60); do
    if ! running; then
      echo "franka-sim exited during start-up; its log:" >&2
      tail -20 "$LOG" >&2
      rm -f "$PIDFILE"
      return 1
    fi
    if "$VENV/bin/franka-sim-check" --host "$HOST" --port "$PORT" --timeout 2 >/dev/null 2>&1; then
      echo "franka-sim serving on $HOST:$PORT (pid $(cat "$PIDFILE")), log $LOG"
      return 0
    fi
    sleep 0.5
  done
  echo "franka-sim did not answer on $HOST:$PORT within 30 s" >&2
  stop
  return 1
}

stop() {
  if ! running; then
    rm -f "$PIDFILE"
    echo "franka-sim not running"
    return 0
  fi
  local pid
  pid="$(cat "$PIDFILE")"
  kill -TERM "$pid"
  for _ in $(seq 1 50); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  if kill -0 "$pid" 2>/dev/null; then
    kill -KILL "$pid"
  fi
  rm -f "$PIDFILE"
  echo "franka-sim stopped (pid $pid)"
}

status() {
  if running; then
    echo "franka-sim running (pid $(cat "$PIDFILE")) on $HOST:$PORT"
  else
    echo "franka-sim not running"
    return 1
  fi
}

case "${1:-}" in
  install) install ;;
  start) start ;;
  stop) stop ;;
  status) status ;;
  *) echo "usage: $0 {install|start|stop|status}" >&2; exit 2 ;;
esac
