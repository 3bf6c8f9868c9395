"""humotion.hardware"""
