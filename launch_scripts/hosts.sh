#!/usr/bin/env bash
# Three "hosts" on one machine: network namespaces vehicle, platform and
# ground, each with one veth link (eth0) to a bridge held by a fourth
# namespace (the switch). Multicast is on and routed on eth0, so DDS
# discovery works as on a LAN; there is no default route, so nothing leaves
# the machine. Needs root (ip netns, nft).
#
#   launch_scripts/hosts.sh up                  create the hosts (10.77.0.1-3/24)
#   launch_scripts/hosts.sh down                remove them
#   launch_scripts/hosts.sh exec HOST CMD...    run CMD on HOST (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET)
#   launch_scripts/hosts.sh loss HOST PCT       drop PCT % of UDP packets in and out of HOST (0: none)
#   launch_scripts/hosts.sh link HOST down|up   pull or plug HOST's cable (the switch-side port)
#   launch_scripts/hosts.sh status              addresses, routes and loss rules
#
# GIMBAL_HOSTS_PREFIX (default gh) prefixes the namespace names, so several
# sets (a test and a soak) can exist at once: gh-vehicle, gh-platform,
# gh-ground, gh-switch. The hosts' addresses are the same in every set.
set -euo pipefail
prefix="${GIMBAL_HOSTS_PREFIX:-gh}"
hosts=(vehicle platform ground)

die() {
  echo "hosts.sh: $*" >&2
  exit 1
}
need_root() {
  [ "$(id -u)" = 0 ] || die "needs root (ip netns add, nft): run as root or skip"
  command -v ip >/dev/null || die "ip (iproute2) not found"
}
addr_of() {
  case "$1" in
    vehicle) echo 10.77.0.1 ;;
    platform) echo 10.77.0.2 ;;
    ground) echo 10.77.0.3 ;;
    *) die "unknown host '$1' (valid: ${hosts[*]})" ;;
  esac
}
ns() { echo "$prefix-$1"; }
port() { echo "$prefix-${1:0:1}"; } # the switch-side end of HOST's cable (names <= 15 bytes)

up() {
  need_root
  down 2>/dev/null || true
  local sw
  sw="$(ns switch)"
  ip netns add "$sw"
  ip -n "$sw" link set lo up
  ip -n "$sw" link add br0 type bridge
  # No IGMP snooping: the bridge floods multicast to every port, as a plain switch.
  ip -n "$sw" link set br0 type bridge mcast_snooping 0
  ip -n "$sw" link set br0 up
  local h n
  for h in "${hosts[@]}"; do
    n="$(ns "$h")"
    ip netns add "$n"
    ip link add "$(port "$h")" netns "$sw" type veth peer name eth0 netns "$n"
    ip -n "$sw" link set "$(port "$h")" master br0
    ip -n "$sw" link set "$(port "$h")" up
    ip -n "$n" link set lo up
    ip -n "$n" addr add "$(addr_of "$h")/24" dev eth0
    ip -n "$n" link set eth0 multicast on
    ip -n "$n" link set eth0 up
    ip -n "$n" route add 224.0.0.0/4 dev eth0
  done
}

down() {
  local h
  for h in "${hosts[@]}" switch; do
    ip netns del "$(ns "$h")" 2>/dev/null || true
  done
}

host_exec() {
  [ $# -ge 2 ] || die "usage: hosts.sh exec HOST CMD..."
  local h="$1"
  shift
  addr_of "$h" >/dev/null
  exec ip netns exec "$(ns "$h")" env ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET "$@"
}

loss() {
  need_root
  [ $# -eq 2 ] || die "usage: hosts.sh loss HOST PCT"
  local h="$1" pct="$2" n
  addr_of "$h" >/dev/null
  [[ "$pct" =~ ^[0-9]+$ ]] && [ "$pct" -le 100 ] || die "loss PCT must be an integer 0..100, got '$pct'"
  command -v nft >/dev/null || die "nft (nftables) not found"
  n="$(ns "$h")"
  ip netns exec "$n" nft delete table inet gimbal_loss 2>/dev/null || true
  [ "$pct" = 0 ] && return 0
  ip netns exec "$n" nft -f - <<EOF
table inet gimbal_loss {
  chain input {
    type filter hook input priority 0; policy accept;
    iifname "eth0" meta l4proto udp numgen random mod 100 < $pct counter drop
  }
  chain output {
    type filter hook output priority 0; policy accept;
    oifname "eth0" meta l4proto udp numgen random mod 100 < $pct counter drop
  }
}
EOF
}

link() {
  need_root
  [ $# -eq 2 ] || die "usage: hosts.sh link HOST down|up"
  addr_of "$1" >/dev/null
  case "$2" in
    down | up) ip -n "$(ns switch)" link set "$(port "$1")" "$2" ;;
    *) die "link state must be down or up, got '$2'" ;;
  esac
}

status() {
  local h
  for h in "${hosts[@]}"; do
    echo "== $h ($(ns "$h"))"
    ip -n "$(ns "$h")" -br addr show dev eth0
    ip -n "$(ns "$h")" route
    ip netns exec "$(ns "$h")" nft list table inet gimbal_loss 2>/dev/null | grep counter || true
  done
}

cmd="${1:-}"
[ ${#prefix} -le 12 ] || die "GIMBAL_HOSTS_PREFIX '$prefix' is longer than 12 characters"
[ -n "$cmd" ] || die "usage: hosts.sh up|down|exec|loss|link|status ..."
shift
case "$cmd" in
  up) up ;;
  down) down ;;
  exec) host_exec "$@" ;;
  loss) loss "$@" ;;
  link) link "$@" ;;
  status) status ;;
  *) die "unknown command '$cmd' (valid: up, down, exec, loss, link, status)" ;;
esac
