#!/usr/bin/env bash
# An SROS2 keystore made with the openssl command line, for machines without a ROS 2 install:
# the same layout `ros2 security create_keystore` / `create_enclave` write, read the same way
# by `itx node`, `itx replay --publish` and rclcpp nodes (see docs/security.md).
#
#   scripts/keystore.sh create KEYSTORE
#       one CA (identity and permissions, as SROS2 makes it) and the domain governance:
#       no unauthenticated participants, discovery and liveliness encrypted, RTPS signed,
#       every topic's data and metadata encrypted with read and write access control.
#   scripts/keystore.sh enclave KEYSTORE NAME [PUBLISH [SUBSCRIBE]]
#       enclave NAME (absolute, e.g. /perception/itx): key, certificate with subject CN=NAME
#       and permissions for domain ${ROS_DOMAIN_ID:-0}. PUBLISH and SUBSCRIBE are
#       space-separated DDS topic patterns (`rt/lidar/points`, `rt/perception/*`; "" for
#       none; absent: `*`, everything, as `create_enclave` grants without a policy). The ROS 2
#       graph topics every participant needs (ros_discovery_info, rt/rosout,
#       rt/parameter_events) are added.
set -euo pipefail -f   # -f: topic patterns such as `*` are not file globs

usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1' "$0" >&2; exit 2; }

subject_ca="/CN=itx_keystore_CA"

create() {
    local ks=$1
    mkdir -p "$ks"/{public,private,enclaves}
    openssl ecparam -name prime256v1 -genkey -noout -out "$ks/private/ca.key.pem.ec"
    openssl pkcs8 -topk8 -nocrypt -in "$ks/private/ca.key.pem.ec" -out "$ks/private/ca.key.pem"
    rm "$ks/private/ca.key.pem.ec"
    openssl req -x509 -new -key "$ks/private/ca.key.pem" -sha256 -days 3650 \
        -subj "$subject_ca" -out "$ks/public/ca.cert.pem"
    for role in identity permissions; do
        ln -sf ca.cert.pem "$ks/public/${role}_ca.cert.pem"
        ln -sf ca.key.pem "$ks/private/${role}_ca.key.pem"
    done
    cat >"$ks/enclaves/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
    sign "$ks" "$ks/enclaves/governance.xml" "$ks/enclaves/governance.p7s"
}

sign() {
    openssl smime -sign -text -in "$2" -out "$3" \
        -signer "$1/public/permissions_ca.cert.pem" -inkey "$1/private/permissions_ca.key.pem"
}

topics_xml() {
    local t
    for t in $1; do printf '            <topic>%s</topic>\n' "$t"; done
}

enclave() {
    local ks=$1 name=$2 publish=${3-*} subscribe=${4-*}
    [[ $name == /* ]] || { echo "enclave name must be absolute: $name" >&2; exit 2; }
    [[ -f $ks/enclaves/governance.p7s ]] || { echo "no keystore at $ks (run: $0 create $ks)" >&2; exit 2; }
    local graph="ros_discovery_info rt/rosout rt/parameter_events"
    local dir=$ks/enclaves${name}
    mkdir -p "$dir"
    # The relative links SROS2 writes, so the CA and governance stay in one place.
    local up
    up=$(printf '../%.0s' $(seq 1 "$(tr -cd / <<<"$name" | wc -c)"))
    ln -sf "${up}../public/identity_ca.cert.pem" "$dir/identity_ca.cert.pem"
    ln -sf "${up}../public/permissions_ca.cert.pem" "$dir/permissions_ca.cert.pem"
    ln -sf "${up}governance.p7s" "$dir/governance.p7s"
    openssl ecparam -name prime256v1 -genkey -noout -out "$dir/key.pem.ec"
    openssl pkcs8 -topk8 -nocrypt -in "$dir/key.pem.ec" -out "$dir/key.pem"
    rm "$dir/key.pem.ec"
    # The subject is CN=NAME, slashes and all (escaped for openssl's /-separated form).
    openssl req -new -key "$dir/key.pem" -subj "/CN=${name//\//\\/}" -out "$dir/req.pem"
    openssl x509 -req -in "$dir/req.pem" -sha256 -days 3650 -set_serial "0x$(openssl rand -hex 8)" \
        -CA "$ks/public/identity_ca.cert.pem" -CAkey "$ks/private/identity_ca.key.pem" \
        -out "$dir/cert.pem"
    rm "$dir/req.pem"
    local now later
    now=$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 hour')
    later=$(date -u +%Y-%m-%dT%H:%M:%S -d '+10 years')
    cat >"$dir/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>CN=$name</subject_name>
      <validity><not_before>$now</not_before><not_after>$later</not_after></validity>
      <allow_rule>
        <domains><id>${ROS_DOMAIN_ID:-0}</id></domains>
        <publish>
          <topics>
$(topics_xml "$graph $publish")
          </topics>
        </publish>
        <subscribe>
          <topics>
$(topics_xml "$graph $subscribe")
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
    sign "$ks" "$dir/permissions.xml" "$dir/permissions.p7s"
}

case ${1:-} in
    create) [[ $# -eq 2 ]] || usage; create "$2" ;;
    enclave) [[ $# -ge 3 && $# -le 5 ]] || usage; enclave "${@:2}" ;;
    *) usage ;;
esac
