#!/usr/bin/env bash
# An SROS2 keystore made with openssl, without the `ros2 security` CLI: the
# layout `ros2 security create_keystore`, `create_enclave` and
# `create_permission` make (what `ros2 security generate_artifacts -k KEYSTORE
# -p POLICY` does), with every enclave of the policy.
#
#   launch_scripts/keystore.sh KEYSTORE [POLICY] [ENCLAVE...]
#
# KEYSTORE  the folder to create or complete (an existing CA and governance are
#           kept, so enclaves can be added later);
# POLICY    the SROS2 policy XML (default params/policy.xml);
# ENCLAVE   the enclaves to make (default: every enclave of the policy).
#
# Environment: ROS_DOMAIN_ID (default 0), the domain the governance and
# permissions name, as sros2 reads it; KEYSTORE_DAYS (default 3650) the
# certificates' validity, which may be negative for an expired certificate
# (tests); GIMBAL_POLICY the gimbal_policy binary (default
# target/release/gimbal_policy, built by cargo if missing).
#
# The layout:
#   public/ca.cert.pem                  the CA (self-signed, EC prime256v1, CN=sros2CA)
#   public/{identity,permissions}_ca.cert.pem -> ca.cert.pem
#   private/ca.key.pem                  its key (PKCS#8, unencrypted as sros2's)
#   private/{identity,permissions}_ca.key.pem -> ca.key.pem
#   enclaves/governance.{xml,p7s}       sros2's default governance, signed
#   enclaves/<path>/cert.pem, key.pem   the enclave's identity (CN=<path>)
#   enclaves/<path>/{identity,permissions}_ca.cert.pem, governance.p7s  links
#   enclaves/<path>/permissions.{xml,p7s}  its permissions from the policy, signed
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
if [ $# -lt 1 ]; then
    sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
fi
ks=$1
policy=${2:-$here/params/policy.xml}
shift $(( $# >= 2 ? 2 : 1 ))
domain=${ROS_DOMAIN_ID:-0}
days=${KEYSTORE_DAYS:-3650}
command -v openssl >/dev/null || { echo "keystore.sh: openssl not found" >&2; exit 1; }
[ -r "$policy" ] || { echo "keystore.sh: cannot read the policy $policy" >&2; exit 1; }
case $domain in ''|*[!0-9]*) echo "keystore.sh: ROS_DOMAIN_ID=$domain is not a number" >&2; exit 1;; esac
case $days in ''|-|*[!0-9-]*|?*-*) echo "keystore.sh: KEYSTORE_DAYS=$days is not a whole number" >&2; exit 1;; esac

gp=${GIMBAL_POLICY:-$here/target/release/gimbal_policy}
if [ ! -x "$gp" ]; then
    (cd "$here" && cargo build --release --quiet --bin gimbal_policy)
fi
# The enclaves asked for, checked against the policy (and the policy itself).
mapfile -t all < <("$gp" enclaves --policy "$policy")
enclaves=("$@")
[ ${#enclaves[@]} -gt 0 ] || enclaves=("${all[@]}")

mkdir -p "$ks"/{public,private,enclaves}
ks=$(cd "$ks" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/openssl.cnf" <<'EOF'
[req]
distinguished_name = dn
prompt = no
[dn]
[ca]
basicConstraints = critical, CA:true, pathlen:1
[leaf]
basicConstraints = CA:false
EOF

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1" 2>/dev/null; chmod 600 "$1"; }
# openssl -subj with the slashes of an enclave path escaped.
subj() { printf '/CN=%s' "${1//\//\\/}"; }
sign() { openssl smime -sign -text -in "$1" -out "$2" -signer "$ks/public/permissions_ca.cert.pem" -inkey "$ks/private/permissions_ca.key.pem"; }
iso() { date -u -d "$(openssl x509 -in "$1" -noout "-$2" | cut -d= -f2)" +%Y-%m-%dT%H:%M:%S; }

# create_keystore: one CA for identities and permissions, as sros2.
if [ ! -f "$ks/public/ca.cert.pem" ] || [ ! -f "$ks/private/ca.key.pem" ]; then
    key "$ks/private/ca.key.pem"
    openssl req -x509 -new -config "$tmp/openssl.cnf" -extensions ca -key "$ks/private/ca.key.pem" \
        -subj /CN=sros2CA -days 3650 -sha256 -out "$ks/public/ca.cert.pem"
fi
for k in identity permissions; do
    ln -sfn ca.cert.pem "$ks/public/${k}_ca.cert.pem"
    ln -sfn ca.key.pem "$ks/private/${k}_ca.key.pem"
done
if [ ! -f "$ks/enclaves/governance.p7s" ]; then
    "$gp" governance --domain "$domain" > "$ks/enclaves/governance.xml"
    sign "$ks/enclaves/governance.xml" "$ks/enclaves/governance.p7s"
fi

# create_enclave + create_permission for each enclave.
for e in "${enclaves[@]}"; do
    found=0
    for a in "${all[@]}"; do [ "$a" = "$e" ] && found=1; done
    [ $found = 1 ] || { echo "keystore.sh: the policy has no enclave $e (it has ${all[*]})" >&2; exit 1; }
    d="$ks/enclaves/${e#/}"
    mkdir -p "$d"
    rel=$(realpath --relative-to="$d" "$ks")
    for f in identity_ca.cert.pem permissions_ca.cert.pem; do ln -sfn "$rel/public/$f" "$d/$f"; done
    ln -sfn "$rel/enclaves/governance.p7s" "$d/governance.p7s"
    key "$d/key.pem"
    openssl req -new -config "$tmp/openssl.cnf" -key "$d/key.pem" -subj "$(subj "$e")" -out "$tmp/req.pem"
    openssl x509 -req -in "$tmp/req.pem" -CA "$ks/public/identity_ca.cert.pem" -CAkey "$ks/private/identity_ca.key.pem" \
        -CAcreateserial -CAserial "$tmp/serial" -days "$days" -sha256 -extfile "$tmp/openssl.cnf" -extensions leaf \
        -out "$d/cert.pem" 2>/dev/null
    "$gp" permissions --policy "$policy" --enclave "$e" --domain "$domain" \
        --not-before "$(iso "$d/cert.pem" startdate)" --not-after "$(iso "$d/cert.pem" enddate)" > "$d/permissions.xml"
    sign "$d/permissions.xml" "$d/permissions.p7s"
    echo "enclave $e: $d"
done
