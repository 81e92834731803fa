# A controller preset for a real table measured no further than its breakaway profile (tribo calibrate
# breakaway): only controller.* keys, so it goes after the table's own file:
#   build/tribo-sim --config config/ballscrew-lugre.yaml --config config/controller-robust.yaml
#   tribo up --config /etc/tribo/tribo.yaml --config /usr/share/tribo/controller-robust.yaml
# Each setting with its reason; docs/presliding.md compares it with the paper's defaults on every scenario.
controller:
  observer_update: exact        # the exact solution of the error dynamics over a sample: cannot go unstable at speed
  observer_input: applied       # the force the plant applied over the interval, right under any loop delay
  presliding_adapt_after_m: 2.0e-5  # learn only 20 um past a reversal: the presliding of ballscrews and guides is
                                    # 1-10 um, where c sgn(v) f_s(x) does not hold and c^ would collapse
  standstill: breakaway         # at rest short of the setpoint, push with the measured breakaway force towards it
  standstill_tolerance_m: 1.0e-6  # ... until within 1 um (two encoder counts of the ballscrew scenario)
  standstill_wait_s: 0.002      # ... once at rest for 2 ms: at a reversal the velocity is zero for a sample or two
                                # while the contact's friction swings through zero, and a push there is a kick
                                # (it drove a limit cycle of +-100 um on the ballscrew with presliding)
  standstill_ramp_s: 0.01       # ... rising to the breakaway force over 10 ms, so the contact gives elastically
  phase_candidates: 200         # track where the measured profile lies: a scan's profile is never aligned to the
                                # micrometre, and one segment off cost the paper's scheme 12.7 N of friction error
                                # (0.42 N with the tracking; docs/presliding.md)
# No bristle and no elastic push: they need the contact's presliding travel, which `tribo calibrate breakaway
# --steps` measures; its presliding.yaml sets them (--config presliding.yaml after this file). On a rigid contact a
# bristle only lags the friction's switch (5.6 against 3.3 N on the rigid ballscrew).
