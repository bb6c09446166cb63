"""The paper's TRC prediction model (eq. 12-21) and the severity classes it takes."""
