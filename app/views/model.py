"""The model and teaching view: equations, the physics in words, guided examples and the model's tables."""

from __future__ import annotations

import panel as pn

from slosh_core import paper

from ..examples import EXAMPLES, GuidedExample, run_example
from ..session import AppSession

CITATION = (f"The model is that of the paper *{paper.TITLE}* ({paper.PUBLISHED}), derived anew from its modal integrals; "
            "the theory manual, docs/model.md, gives every step and where this model differs from the paper's.")

EQUATIONS = (
    ("Coordinates and wave height (N modes, those of the chosen mode set: 5 in the paper; Y ≡ 0; lengths in d, "
     "time in √(M/k); the modes' shapes ψ_n in the frequency table below)",
     r"$$P = (X,\,q_1,\dots,q_N),\qquad \eta(r,\theta,t) = \sum_{n=1}^{N} q_n(t)\,\psi_n(r,\theta)$$"),
    ("Lagrangian with a configuration-dependent mass matrix",
     r"$$\begin{aligned}L &= \tfrac12\,\dot P^{\mathsf T}\,\mathbb M(P)\,\dot P - U(P),\\ "
     r"\mathbb M(P) &= \mathbb M^0 + \mathbb M^1_{j}P_j + \mathbb M^2_{jl}P_jP_l,\qquad "
     r"U = \tfrac12 P^{\mathsf T}KP + U^4_{ijkl}P_iP_jP_kP_l\end{aligned}$$"),
    ("Equations of motion (Euler–Lagrange; the paper's Eq. 23)",
     r"$$\mathbb M(P)\,\ddot P + \Gamma(P)[\dot P,\dot P] + \frac{\partial U}{\partial P} = Q,\qquad "
     r"\Gamma_{ijk} = \partial_k\mathbb M_{ij} - \tfrac12\,\partial_i\mathbb M_{jk}$$"),
    ("Damping and excitation",
     r"$$Q = -C(P,\dot P)\,\dot P + E_{ex}\cos(\nu_x t)\,e_X,\qquad "
     r"C = \mathrm{diag}\big(2\zeta_x,\; 2(\zeta_n + \zeta_b)\,\nu_n\,\mathbb M^0_{nn}\big)$$"),
    ("Miles' ring baffle (the paper's Eq. 18): logarithmic decrement, added as ζ_b = δ/2π to every mode",
     r"$$\delta = 6\sqrt{2\pi}\,\Big[1-\big(1-\tfrac{w}{a}\big)^2\Big]^{3/2}\,e^{-4.6\,D/a}\,"
     r"\sqrt{\eta_{max}/d}$$"),
)

PHYSICS = f"""
### Planar and swirling sloshing
The tank is pushed along *x* only, and the structure couples to the liquid through the planar primary mode
q1 (ψ1 = J1 cos θ) alone. So a **planar** motion, with the nonplanar modes q2 (J1 sin θ) and q5 (J2 sin 2θ)
(in a larger mode set, every sin mode) at rest, always exists. When it is unstable, q2 and q5 grow from any
small disturbance and the free surface starts to travel around the wall: **swirling** (nonplanar) sloshing,
although nothing pushes sideways.

### Synchronous Hopf bifurcation
As ν_x passes a critical value the planar motion loses stability and the (q2, dq2/dt) portrait changes from a
focus at the origin into a limit cycle. The primary (q2) and secondary (q5) nonplanar modes bifurcate at
the *same* parameter value, because they share one critical eigenvector; the paper calls this synchronous.
It reports, for system A at E_ex = {paper.E_EX:.3f}, a supercritical bifurcation at
ν_x = {paper.BIFURCATION_POINTS[0]} and a subcritical one at {paper.BIFURCATION_POINTS[1]}, and no nonplanar motion
below E_ex ≈ {paper.E_MIN}. The model here is derived anew from the modal integrals, so its band can differ from the
paper's.

### Damping osmosis
A damper on the structure lowers the vibration *and* the sloshing: its damping passes through the liquid.
A ring baffle suppresses the sloshing strongly, but its effect on the structure depends on the frequency.
Away from the sloshing frequency it helps, while near ν1 it behaves like negative damping and the vibration
grows, because the sloshing liquid was absorbing it. Hence the paper's conclusion that a wider baffle is not
always better.
"""


def example_card(session: AppSession, example: GuidedExample) -> pn.FlexBox:
    """Return a button that applies ``example`` in one click and opens its view, next to what to look for."""
    button = pn.widgets.Button(label=example.title, width=340, color="light")
    button.on_click(lambda _event: run_example(session, example))
    return pn.FlexBox(button, pn.pane.Markdown(example.look_for, sizing_mode="stretch_width", min_width=300,
                                               margin=(0, 10)), sizing_mode="stretch_width")


def summary_tables(session: AppSession) -> tuple[pn.pane.Alert, pn.FlexBox]:
    """Return the parameter, frequency and coefficient tables of the current system, and the alert that says
    why there are none, for the view's own column.

    The panes stay; only their tables change, so a new ν_x does not rebuild the view in the browser.
    """
    task = session.model

    def table(name):
        return pn.bind(lambda s: None if s is None else getattr(s, name), task.param.result)

    options = {"index": False, "sizing_mode": "stretch_width", "float_format": "{:.6g}".format}
    tables = pn.FlexBox(
        pn.Column("#### Parameters", pn.pane.DataFrame(table("parameters"), **options), width=560),
        pn.Column("#### Linear and coupled frequencies", pn.pane.DataFrame(table("frequencies"), **options),
                  width=420),
        pn.Column("#### Nonzero coefficients of 𝕄(q)", pn.pane.DataFrame(table("coefficients"), height=420,
                                                                          **options), width=300),
        sizing_mode="stretch_width", visible=task.param.error.rx.not_(),
    )
    alert = pn.pane.Alert(task.param.error, alert_type="danger", visible=task.param.error.rx.bool())
    return alert, tables


def equation_panes() -> list[pn.viewable.Viewable]:
    """Return each equation under its title, as panes of the view's own column: a column of its own per
    equation would draw the same and cost a model more per page."""
    return [pane for title, latex in EQUATIONS
            for pane in (pn.pane.Markdown(f"*{title}*", margin=(0, 10)),
                         pn.pane.LaTeX(latex, renderer="mathjax", styles={"font-size": "1.05em"}))]


def text(markdown: str) -> pn.pane.Markdown:
    """Return ``markdown`` as a pane as wide as the view, so that it wraps instead of running off its edge."""
    return pn.pane.Markdown(markdown, sizing_mode="stretch_width")


def model_view(session: AppSession) -> pn.Column:
    """Return the model and teaching view (one column: nested ones would draw the same, with more models)."""
    return pn.Column(
        text("## The model"),
        text(CITATION),
        *equation_panes(),
        text(PHYSICS),
        text("### Guided examples"),
        text("One click sets the paper's case, recomputes and opens the view where the effect shows, with what to "
             "watch above the plots; the summary line there lists the tail amplitudes to compare."),
        *(example_card(session, e) for e in EXAMPLES),
        text("## The current system"),
        *summary_tables(session),
        sizing_mode="stretch_width",
    )
