#ifndef FLOWCLAS_SCORE_FORMULA_H_
#define FLOWCLAS_SCORE_FORMULA_H_

// The anomaly score formulas (section 6 of the FlowCLAS method), from the flow's output z (the
// normalised feature h mapped to the base) and the base's mu and sigma, per feature cell:
//
//   kOfficial: p = exp(mean_c(-u^2/2 - log sigma)), u = (z - mu) / sigma, bilinearly upsampled
//              to the image, score = 1 - p. The released FlowCLAS code's score.
//   kPaper:    m = mean_c log N(z; mu, sigma) (with the 2 pi constant), upsampled in log space,
//              score = 1 - exp(m).
//   kDensity:  m = (log p_Z(z) + log|det dz/dh|) / C = log p(h) / C, the flow's exact
//              log-likelihood of the normalised feature per dimension (the two above leave the
//              log-det out, so they score z's distance from the base, not h's density);
//              upsampled in log space, score = 1 - exp(m). Not the official score: measured on the
//              synthetic demo it cuts FPR95 (docs/results.md of the source tree).
//
// A public header (installed with flowclas/detector.h, standard C++ only) that the model's own
// code uses too: the one definition of the formulas for the library's users and its internals.

namespace flowclas {

enum class ScoreFormula { kOfficial, kPaper, kDensity };

}  // namespace flowclas

#endif  // FLOWCLAS_SCORE_FORMULA_H_
