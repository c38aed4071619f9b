"""Drawing shared by every figure: one colour per controller, the front of a deployment
tuning."""
