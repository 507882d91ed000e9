// Exact (erf-form) GELU, as torch.nn.GELU() computes it. GLSL has no erf(): we use
// Abramowitz & Stegun 7.1.26 (|error| <= 1.5e-7 on erf), far below float32 GELU tolerances.
#ifndef OFFNET_GELU_GLSL
#define OFFNET_GELU_GLSL
float offnet_erf(float x) {
    float ax = abs(x);
    float t = 1.0 / (1.0 + 0.3275911 * ax);
    float poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    float y = 1.0 - poly * exp(-ax * ax);
    return x < 0.0 ? -y : y;
}
float gelu(float x) { return 0.5 * x * (1.0 + offnet_erf(x * 0.70710678118654752)); }
#endif
