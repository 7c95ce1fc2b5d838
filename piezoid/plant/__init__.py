"""Plant identification: frequency responses, transfer-function fits, reduced models.

Pure numerics (no I/O, no click, no matplotlib).
"""
