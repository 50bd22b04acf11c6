"""An independent, vectorised numpy statement of the model's right-hand side at constant speed.

Written from the equations, not from the kernel, so the tests can check one against the other; the
benchmark times it as the plain-numpy RK4 baseline. ``compiled_rhs`` wraps the kernel's right-hand side
for scipy's solvers.
"""

import numpy as np

from shaft_ros.model import RPM_TO_RAD_S, Model


def numpy_rhs(params, rpm):
    """f(t, s) -> ds/dt for ``params`` at constant speed ``rpm`` [rev/min], crank angle omega * t [rad]."""
    p = params
    model = Model(p)
    omega = rpm * RPM_TO_RAD_S
    kt, kl, kc = np.asarray(p.k_t), np.asarray(p.k_l), np.asarray(p.k_c)
    ct = Model.damping_coefficients(kt, np.asarray(p.inertia), p.damping_ratio_torsional)
    cl = Model.damping_coefficients(kl, np.asarray(p.mass), p.damping_ratio_axial)
    inertia, mass = np.asarray(p.inertia), np.asarray(p.mass)
    phases = np.asarray(p.firing_phase)
    r, lam, mh, eps = p.crank_radius, p.speed_ratio_lambda, p.reciprocating_mass, p.sign_smoothing
    gas_c, thr_c = np.asarray(p.gas_force), np.asarray(p.propeller_thrust_force)
    scale = (rpm / p.rated_rpm) ** 2 if p.load_law == "propeller" else 1.0
    pl = kl * r * p.pin_length**2 / (8.0 * p.pin_bending_stiffness)
    i_rot = inertia[1:] - mh * model.mean_slider_velocity_squared
    mean_torque = model.mean_engine_torque

    def harmonics(coef, a):
        return coef[0] * np.cos(a) + coef[1] * np.cos(2 * a) + coef[2] * np.sin(a) + coef[3] * np.sin(2 * a)

    def f(t, s):
        b, y, bd, yd = s[0:12:2], s[1:12:2], s[12:24:2], s[13:24:2]
        if eps > 0:
            sg, ab = np.tanh(b / eps), eps * (np.logaddexp(b / eps, -b / eps) - np.log(2.0))
        else:
            sg, ab = np.sign(b), np.abs(b)
        torque = kt * b + kc * sg * y + ct * bd
        force = kl * y + kc * ab + cl * yd

        phi = omega * t
        a = phi + phases
        root = np.sqrt(1.0 - (lam * np.sin(a)) ** 2)
        dy = -r * np.sin(a) - r * lam * np.sin(a) * np.cos(a) / root
        d2y = (-r * np.cos(a) - r**2 / p.rod_length * np.cos(2 * a) / root
               - r**4 / p.rod_length**3 * np.sin(2 * a) ** 2 / (4.0 * root**3))
        piston = scale * harmonics(gas_c, a) * p.gas + mh * d2y * omega**2 * p.reciprocating_inertia
        if p.rod_angle == "exact":
            alpha = np.arcsin(lam * np.sin(a))
            m_crank = piston * r * np.sin(a + alpha) / np.cos(alpha)
            p_radial = piston * np.cos(a + alpha) / np.cos(alpha)
        else:
            m_crank, p_radial = piston * r * np.sin(a), piston * np.cos(a)
        crank_inertia = {"off": inertia[1:],
                         "paper": inertia[1:] * (1.0 - lam * np.cos(2 * a)),
                         "exact": i_rot + mh * dy**2}[p.variable_inertia]

        m_prop = (scale * p.propeller_torque_amplitude * np.cos(p.propeller_blades * phi) * p.propeller_torque
                  - scale * mean_torque * p.steady_load)
        p_prop = scale * harmonics(thr_c, phi) * p.propeller_thrust
        t_pad = np.concatenate([[0.0], torque, [0.0]])
        f_pad = np.concatenate([[0.0], force, [0.0]])
        acc_t = (np.diff(t_pad) + np.concatenate([[m_prop], m_crank])) / np.concatenate([[inertia[0]], crank_inertia])
        acc_x = (np.diff(f_pad) + np.concatenate([[p_prop], pl * p_radial])) / mass
        out = np.empty(24)
        out[:12] = s[12:]
        out[12::2] = np.diff(acc_t)
        out[13::2] = np.diff(acc_x)
        return out

    return f


def numpy_rk4(f, s0, dt, n_steps, decim):
    """Classic RK4 of f(t, s) from s0 at t = 0; returns the states (n_steps // decim, 24) every decim steps."""
    s = np.array(s0, float)
    out = []
    t = 0.0
    for k in range(1, n_steps + 1):
        k1 = f(t, s)
        k2 = f(t + dt / 2, s + dt / 2 * k1)
        k3 = f(t + dt / 2, s + dt / 2 * k2)
        k4 = f(t + dt, s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = k * dt
        if k % decim == 0:
            out.append(s)
    return np.array(out)


def compiled_rhs(params, rpm):
    """f(t, s) -> ds/dt through the compiled kernel at constant speed ``rpm`` [rev/min], for scipy's solvers."""
    from shaft_ros import kernel as K

    model = Model(params)
    omega = rpm * RPM_TO_RAD_S
    def f(t, s):
        ds = np.empty(24)
        K.rhs(np.ascontiguousarray(s), omega * t, omega, 0.0, model.coefficients, model.segments, model.masses,
              model.cylinders, ds)
        return ds

    return f
