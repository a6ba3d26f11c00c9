"""Emitters: the Jinja2 environment, Verilog, MaxJ and firmware C."""
