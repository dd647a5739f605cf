"""Test helper: a smooth barycenter trajectory and the xi(t) it induces through (39)."""
import numpy as np

from nsb_controller import tasks
from nsb_controller.paths import path_frame


class Trajectory:
    """p_b(t) = c0 + c1 t + A sin(w t + phi); xi(t) from (39) by fine RK4."""

    def __init__(self, path, xi0, offset_path, vel, amp, w=0.7, phase=0.3,
                 u_los=1.0, delta_0=15.0, k_xi=0.5, t_end=2.0, h=1e-3):
        fr = path_frame(path, xi0)
        self.path, self.u, self.d0, self.k = path, u_los, delta_0, k_xi
        self.c0 = fr.p + fr.R @ np.asarray(offset_path, float)
        self.c1 = np.asarray(vel, float)
        self.A = np.asarray(amp, float)
        self.w, self.phase, self.h = w, phase, h
        n = int(round(t_end / h))
        self.ts = np.arange(n + 1) * h
        xis = np.empty(n + 1)
        xis[0] = xi0
        for k in range(n):
            t, x = self.ts[k], xis[k]
            k1 = self.xi_dot(t, x)
            k2 = self.xi_dot(t + h / 2, x + h / 2 * k1)
            k3 = self.xi_dot(t + h / 2, x + h / 2 * k2)
            k4 = self.xi_dot(t + h, x + h * k3)
            xis[k + 1] = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.xis = xis

    def p_b(self, t):
        return self.c0 + self.c1 * t + self.A * np.sin(self.w * t + self.phase)

    def pdot_b(self, t):
        return self.c1 + self.A * self.w * np.cos(self.w * t + self.phase)

    def xi_dot(self, t, xi):
        fr = path_frame(self.path, xi)
        e = tasks.path_error_position(fr, self.p_b(t))
        return tasks.xi_dot_law(fr, e, self.u, self.d0, self.k)

    def state(self, k):
        """Everything analytic at grid index k: frame, e, e_dot, xi, xi_dot, xi_ddot."""
        t, xi = self.ts[k], self.xis[k]
        fr = path_frame(self.path, xi)
        e0 = tasks.path_error_position(fr, self.p_b(t))
        xd = tasks.xi_dot_law(fr, e0, self.u, self.d0, self.k)
        e, ed = tasks.path_error(fr, self.p_b(t), self.pdot_b(t), xd)
        xdd = tasks.xi_ddot_law(fr, e, ed, xd, self.u, self.d0, self.k)
        return dict(t=t, xi=xi, fr=fr, e=e, e_dot=ed, xi_dot=xd, xi_ddot=xdd,
                    p_b=self.p_b(t), pdot_b=self.pdot_b(t))
