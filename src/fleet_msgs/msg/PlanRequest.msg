# The acoustic link asks the topside supervisor for the plans of its slot.
builtin_interfaces/Time stamp           # the step the topside's TDMA slot started at
builtin_interfaces/Time plan_start      # the plans start here (the slot's end, on a control step)
builtin_interfaces/Time next_plan_start # and the next ones there
uint32 reports_delivered                # state reports the link has delivered so far (answer after these)
