/* The contact law of docs/contact-model.md section 3: linear normal spring with viscous
   damping (clamped >= 0), tangential spring with history and a Coulomb limit mu*kn*delta.
   Shared by pair bsem and the walls/bar. */
#ifndef BSEM_CONTACT_LAW_H
#define BSEM_CONTACT_LAW_H

#include <cmath>

struct ContactLaw {
  double kn = 0.0;             // normal stiffness (N/m)
  double kt = 0.0;             // tangential stiffness (N/m)
  double mu = 0.0;             // Coulomb friction coefficient
  double damp_normal = 0.0;    // normal damping ratio zeta_n
  // a frictionless law (mu = 0 or kt = 0) keeps no history and has F_t = 0
  bool has_history() const { return mu > 0.0 && kt > 0.0; }
};

/* Force F on body 1 (the vertex owner) of one contact.
   delta > 0: overlap; N: unit normal on body 1 (pointing away from body 2's feature);
   vrel: velocity of body 1 relative to body 2 at the contact point; meff: m1 m2/(m1+m2)
   (wall/bar: m1); dt: the time step of the history increment (pass ContactHistory::dt():
   0 in the setup force evaluation, see contact_history.h); xi: the contact's tangential
   displacement (updated in place: xi += v_t dt, then capped), or nullptr when the law has
   no history.
   Optional outputs fn_out, ft_out: the normal and tangential components (along N, T). */
inline void contact_force(const ContactLaw &law, double delta, const double N[2],
                          const double vrel[2], double meff, double dt, double *xi, double F[2],
                          double *fn_out = nullptr, double *ft_out = nullptr)
{
  const double T[2] = {-N[1], N[0]};
  const double vn = vrel[0] * N[0] + vrel[1] * N[1];
  double fn = law.kn * delta;
  if (law.damp_normal != 0.0) {
    const double cn = 2.0 * law.damp_normal * std::sqrt(law.kn * meff);
    fn = fn - cn * vn;
  }
  if (fn < 0.0) fn = 0.0;
  double ft = 0.0;
  if (xi && law.has_history()) {
    const double vt = vrel[0] * T[0] + vrel[1] * T[1];
    *xi = *xi + vt * dt;
    ft = -law.kt * (*xi);
    const double fmax = law.mu * law.kn * delta;
    if (std::fabs(ft) > fmax) {
      const double s = (*xi > 0.0) ? 1.0 : ((*xi < 0.0) ? -1.0 : 0.0);
      *xi = s * fmax / law.kt;
      ft = -law.kt * (*xi);
    }
  }
  F[0] = fn * N[0] + ft * T[0];
  F[1] = fn * N[1] + ft * T[1];
  if (fn_out) *fn_out = fn;
  if (ft_out) *ft_out = ft;
}

#endif
