# The DDS link of `openmaster console --transport dds` and `openmaster follower` (section `dds`
# of either command's --config; link::DdsConfig, src/link/dds_transport.hpp). These are the
# defaults: everything stays on this machine.
dds:
  domain_id: -1                # -1: ROS_DOMAIN_ID from the environment, else 0 (range 0..232)
  network_interface: lo        # the only interface CycloneDDS uses; a two-machine setup names its
                               # dedicated link interface here
  peers: [localhost]           # unicast discovery peers (the other machine's address)
  allow_multicast: false       # multicast discovery/data off
  max_auto_participant_index: 32
  partition: ""                # DDS partition; "" is ROS 2's default partition
  topic_namespace: openmaster  # topics rt/<namespace>/<right|left>/master_state, follower_state, …
  history_depth: 10            # keep-last depth (ROS 2 default profile)
  world_frame_id: console_world
  realtime_priority: 0         # SCHED_FIFO priority of CycloneDDS's threads (--rt-priority)
  extra_xml: ""
  security:                    # DDS Security with Debian's CycloneDDS plugins
    enabled: false
    identity_ca: ""            # PEM
    identity_certificate: ""   # PEM, signed by identity_ca
    private_key: ""            # PEM
    permissions_ca: ""         # PEM
    governance: ""             # S/MIME-signed governance (openssl smime -sign … -text)
    permissions: ""            # S/MIME-signed permissions (subject_name "CN=…,O=…,C=…")
    plugin_dir: /usr/lib/x86_64-linux-gnu/libddsc0debian
