"""SynthDark: a physically based low-light camera model, a night benchmark generator and training pairs."""
