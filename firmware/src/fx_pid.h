/* PID stage shared by the chains (internal). */
#ifndef MRACT_FX_PID_H
#define MRACT_FX_PID_H

#include "mract_fx.h"

/* r, y in Q(e_frac) (s18), ff in Q3.28; returns the clamped current in Q3.14. */
int32_t fx_pid_step(mract_fx_pid *c, int32_t r, int32_t y, int32_t ff);
void fx_pid_reset(mract_fx_pid *c);
/* the shifts of the gains' fraction counts, once the gains and e_frac are set */
void fx_pid_setup(mract_fx_pid *c);

#endif
