# The radio link between the ground station and the vehicles as one receiving end saw a
# control step (sanm_common.link; docs/link_study.md). Published only when a link is
# configured (link.uplink / link.downlink not ideal):
#   /link/uplink   the ground station's end (the cable controller): endpoints quad1..quadn
#                  (each vehicle's cable state q_i, omega_i), then the payload (motion capture);
#   /quad<i>/link  vehicle i's end of the downlink (its attitude controller): one endpoint,
#                  its cable setpoint u_i.
std_msgs/Header header
uint64 step
uint8 UPLINK=0
uint8 DOWNLINK=1
uint8 direction
# [s] per endpoint: age of the sample the receiving node acted on in this step (now - the
# time it was sent; in lockstep whole control periods)
float64[] age
# per endpoint, since the start: messages sent, lost on the way, delivered, and delivered
# after a newer one (order: reorder; dropped)
uint64[] sent
uint64[] lost
uint64[] delivered
uint64[] stale
