//! Analysis (decomposition) sequences `a_k`, `b_k` (thesis eq. 4.30–4.37), derived from the
//! Euler–Frobenius polynomial. (Being written.)
