# The machine's tribo configuration, read by every tribo service (/etc/tribo/tribo.yaml). Any parameter of
# `tribo params` may be set here; the scenarios in /usr/share/tribo/ (paper.yaml, ballscrew.yaml, drive.yaml)
# show them with their reasons. Unset keys keep their defaults: the paper's table and controller.
run:
  domain_id: 17         # every process of one machine on one DDS domain
  network: subnet       # host: DDS on this host only (every process and tool of the machine alike)
  out_dir: /var/lib/tribo/runs/manual   # for a monitor started by hand; the tribo-monitor service makes a new
                                        # directory per start under /var/lib/tribo/runs
rt:
  plant_priority: 80    # SCHED_FIFO priorities and CPUs: keep the units' CPUAffinity= and LimitRTPRIO= in step
  controller_priority: 80
  plant_cpu: 1
  controller_cpu: 1
  monitor_cpu: 0
controller:
  start: enable         # a started controller waits for `tribo enable controller` (the units force this)
