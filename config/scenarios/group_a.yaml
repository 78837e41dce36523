# Group A (paper Sec. 5): model-matched plant (m0 = m0', J0 = J0', m_i = m_i',
# J_i = J_i'), no external disturbance; the paper's circular reference with
# the heading attitude. Both controllers must track well here ("fair tuning").
/**:
  ros__parameters:
    scenario:
      name: "group_a"
      description: "model matched, undisturbed, paper circle"
