"""An external cdpr-bench method in plain Python (numpy only): the protocol's example.

It is deliberately standalone, as a program in any other language would be: it imports nothing
of cdpr-bench and writes the equations itself. Protocol (docs/adding-a-method.md, "A method in
another language"): one JSON request per line on stdin, one JSON answer per line on stdout,
until stdin closes.

The solver: Levenberg-Marquardt with its steps projected onto the bounds (see :func:`solve`) on
the n + 6 equations  l_i(q) - l_i = 0,  sum f_i u_i + G = 0,  sum f_i b_i x u_i + (R c) x G = 0  in
z = [X, Y, Z, theta, phi, psi, f_1..f_n], with R = Rx Ry Rz, b_i = R B_i, L_i = P_i - X - b_i,
u_i = L_i / |L_i|, G = [0, 0, -m g], and the analytic Jacobian, from the request's start. One
iteration is one trial step.
"""

import json
import math
import sys
import time

import numpy as np


def rotation(a):
    """R = Rx Ry Rz and [dR/dtheta, dR/dphi, dR/dpsi]."""
    (ct, cp, cs), (st, sp, ss) = np.cos(a), np.sin(a)
    rx, drx = np.array([[1, 0, 0], [0, ct, -st], [0, st, ct]]), np.array([[0, 0, 0], [0, -st, -ct], [0, ct, -st]])
    ry, dry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]), np.array([[-sp, 0, cp], [0, 0, 0], [-cp, 0, -sp]])
    rz, drz = np.array([[cs, -ss, 0], [ss, cs, 0], [0, 0, 1]]), np.array([[-ss, -cs, 0], [cs, -ss, 0], [0, 0, 0]])
    return rx @ ry @ rz, [drx @ ry @ rz, rx @ dry @ rz, rx @ ry @ drz]


def equations(z, robot, lengths):
    """Residual r (n + 6) and Jacobian J ((n + 6) x (6 + n)) at z."""
    anchors, attach = np.array(robot["anchors"]), np.array(robot["attachments"])
    cog, n, f = np.array(robot["center_of_gravity"]), len(anchors), z[6:]
    gravity = np.array([0.0, 0.0, -robot["mass"] * robot["gravity"]])
    rot, d_rot = rotation(z[3:6])
    b = attach @ rot.T
    cable = anchors - z[:3] - b
    length = np.linalg.norm(cable, axis=1)
    u = cable / length[:, None]
    moment = np.cross(b, f[:, None] * u).sum(0) + np.cross(rot @ cog, gravity)
    r = np.concatenate([length - lengths, u.T @ f + gravity, moment])
    jac = np.zeros((n + 6, 6 + n))
    for j in range(6):
        if j < 3:  # a position: dL_i = -e_j
            db, dc, d_cable = np.zeros((n, 3)), np.zeros(3), np.tile(-np.eye(3)[j], (n, 1))
        else:  # an angle: dL_i = -dR B_i
            db, dc = attach @ d_rot[j - 3].T, d_rot[j - 3] @ cog
            d_cable = -db
        dl = np.sum(u * d_cable, axis=1)
        du = (d_cable - u * dl[:, None]) / length[:, None]
        d_moment = (np.cross(db, f[:, None] * u) + np.cross(b, f[:, None] * du)).sum(0) + np.cross(dc, gravity)
        jac[:, j] = np.concatenate([dl, du.T @ f, d_moment])
    jac[n:, 6:] = np.vstack([u.T, np.cross(b, u).T])
    return r, jac


def solve(request):
    """One request -> one answer: Levenberg-Marquardt steps (Marquardt's diagonal scaling,
    damping mu), each projected onto the bounds; a step that lowers Delta is taken and mu
    shrinks, otherwise mu grows. Stops when Delta < tol (converged), at the cap or the time
    limit, or when mu is so large that no step helps any more (failed)."""
    clock = time.perf_counter()
    robot, lengths = request["robot"], np.array(request["lengths"])
    if robot["cables"]["model"] != "ideal" or robot["pulleys"] is not None:
        return {"z": request["start"], "iterations": 0, "status": "failed",
                "message": "python-lm knows ideal cables to point anchors only"}
    lower, upper = np.array(robot["bounds"]["lower"]), np.array(robot["bounds"]["upper"])
    cap = request["max_iterations"] if request["max_iterations"] is not None else 200
    limit = request["time_limit"] if request["time_limit"] is not None else math.inf
    tol = float(request["params"].get("tol", 1e-20))
    z = np.clip(np.array(request["start"], dtype=float), lower, upper)
    r, jac = equations(z, robot, lengths)
    delta, mu, nfev, history, status = float(r @ r), 1e-3, 1, [], "max-iterations"
    while len(history) < cap:
        if delta < tol or mu > 1e12:
            status = "converged" if delta < tol else "failed"
            break
        if time.perf_counter() - clock >= limit:
            status = "time-limit"
            break
        normal = jac.T @ jac
        trial = np.clip(z + np.linalg.solve(normal + mu * np.diag(np.diag(normal) + 1e-12), -jac.T @ r), lower, upper)
        r_trial, jac_trial = equations(trial, robot, lengths)
        nfev += 1
        if r_trial @ r_trial < delta:
            z, r, jac, delta, mu = trial, r_trial, jac_trial, float(r_trial @ r_trial), mu / 3
        else:
            mu *= 4
        history.append(delta)
    return {"z": z.tolist(), "iterations": len(history), "status": status, "message": f"Delta {delta:.3g}, mu {mu:.3g}",
            "nfev": nfev, "history": history, "solve_time": time.perf_counter() - clock}


if __name__ == "__main__":
    for line in sys.stdin:
        print(json.dumps(solve(json.loads(line))), flush=True)
