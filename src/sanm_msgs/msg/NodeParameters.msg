# The effective parameters one node of a run runs with (sanm_common.run_params): every node
# publishes one at its start on /sanm/node_params, latched (TRANSIENT_LOCAL, depth 1 per
# node), so a node or a recorder that comes later gets it; the recorder keeps every one in
# the bag, the plant compares the keys that must agree before it starts the run.
# fully qualified node name (/cable_sim, /payload_controller, /quad1/attitude_controller, /recorder)
string node
# the token of the node's liveliness beacon (sanm_common.liveliness; "" with liveliness off):
# which node of that name this is (a second graph on the same ROS domain has others)
string token
# the payload controller: the controller it runs (controller.kind: baseline | sanm); any
# other node: the controller it was told (controller.kind, or the older sanm.enabled), ""
# when it was told none (then it has no say in the run's controller)
string controller
# sha256 (hex) of the UTF-8 bytes of parameters
string hash
# every parameter of the node as YAML (a nested mapping, keys sorted; sanm_common.run_params.dump)
string parameters
