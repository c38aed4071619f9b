"""Episodes: what one depends on (EpisodeSpec), what it gave (Episode and its metrics of
SPEC 3), and the twin that computes them in process."""
