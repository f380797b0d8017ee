"""core.bt"""
