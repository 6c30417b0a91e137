# Makes conf/ the package pipeline.conf (pipeline/conf links here), so that Hydra finds the shipped
# configs as pkg://pipeline.conf in a source tree, an editable install and a wheel alike.
