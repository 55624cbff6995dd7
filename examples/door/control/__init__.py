"""Control laws of the door task, built with CasADi."""
