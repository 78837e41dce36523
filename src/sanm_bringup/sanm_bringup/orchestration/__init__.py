"""Running the node graph: private ROS domains (:mod:`.domain`), process layouts
(:mod:`.layouts`), nodes in this process or as OS processes (:mod:`.graph`,
:mod:`.inprocess`), composed processes (:mod:`.container`), the live view's process
(:mod:`.live_process`), one run (:mod:`.run`), the demo (:mod:`.demo`), the soak
(:mod:`.soak`) and the smoke node (:mod:`.smoke`). The top room: imports
:mod:`sanm_bringup.bags` (the recorder, reading bags, the report) and
:mod:`sanm_bringup.common`; nothing imports it but the entry points and bench/."""
